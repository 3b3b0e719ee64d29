// Tests of custom joints (Simbody's FunctionBased mobilizer) through plugin/src/system,
// the wire Jacobian (core/src/paths/wire_kinematics.cpp), inverse dynamics and marker IK.
#include <Eigen/Geometry>
#include <somato/core/model/custom_joint.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/kinematics/marker_ik.h>
#include <somato/plugin/system/convert.h>
#include <somato/plugin/system/system.h>

#include "custom_joint_model.h"
#include "test_support.h"

#include <cstdio>
#include <random>

namespace somato {
namespace custom_joint_system_test {

/// Random coordinates inside each coordinate's range (away from the bounds).
Eigen::VectorXd randomCoordinates(const SomatoSystem& sys, std::mt19937& rng) {
  Eigen::VectorXd q = defaultCoordinates(sys.model(), sys.topology());
  std::uniform_real_distribution<double> U(0.1, 0.9);
  for (const Link& L : sys.topology().links) {
    if (L.type != JointType::Custom) continue;
    const Joint& J = sys.model().joints[L.joint];
    for (int i = 0; i < L.coord_count; ++i)
      q[L.coord_offset + i] = J.coordinates[i].min + U(rng) * (J.coordinates[i].max - J.coordinates[i].min);
  }
  return q;
}

TEST(CustomJointSystem, CoordinatesRoundTripAndSimbodyMatchesTheJointDefinition) {
  SomatoSystem sys(test::customLegModel());
  const Topology& t = sys.topology();
  std::mt19937 rng(5);
  SimTK::State s = sys.makeDefaultState();
  EXPECT_EQ(sys.getCoordinates(s), defaultCoordinates(sys.model(), t));
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = randomCoordinates(sys, rng);
    sys.setCoordinates(s, q);
    sys.system().realize(s, SimTK::Stage::Position);
    EXPECT_EQ(sys.getCoordinates(s), q);
    for (size_t k = 0; k < t.links.size(); ++k) {
      const Link& L = t.links[k];
      if (L.type != JointType::Custom) continue;
      const CustomJointMap map = resolveCustomJoint(sys.model().joints[L.joint]);
      Mat3 R;
      Vec3 p;
      customJointTransform(map, q.data() + L.coord_offset, R, p);
      const SimTK::Transform X = sys.mobilizedBody(int(k)).getMobilizerTransform(s);
      worst = std::max({worst, (toEigen(X.R()) - R).cwiseAbs().maxCoeff(),
                        (toEigen(X.p()) - p).cwiseAbs().maxCoeff()});
    }
  }
  std::printf("custom joints: Simbody X_FM vs customJointTransform: %.3g\n", worst);
  EXPECT_LT(worst, 1e-14);
}

TEST(CustomJointSystem, PoseGeometryPointVelocitiesEqualSimbodyStationVelocities) {
  SomatoSystem sys(test::customLegModel());
  const Topology& t = sys.topology();
  std::mt19937 rng(9);
  std::normal_distribution<double> N(0, 1.5);
  SimTK::State s = sys.makeDefaultState();
  PoseGeometry pose;
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    sys.setCoordinates(s, randomCoordinates(sys, rng));
    Eigen::VectorXd u(t.ndof);
    for (int d = 0; d < t.ndof; ++d) u[d] = N(rng);
    sys.setSpeeds(s, u);
    sys.system().realize(s, SimTK::Stage::Velocity);
    sys.fillPoseGeometry(s, pose);
    for (const Marker& m : sys.model().markers) {
      const int link = t.findLink(m.body);
      const Vec3 p = pose.pointInGround(link, m.position_m);
      Vec3 v = Vec3::Zero();
      for (int l = link; l >= 0; l = t.links[l].parent)
        for (int d = t.links[l].dof_offset; d < t.links[l].dof_offset + t.links[l].dof_count; ++d)
          v += pose.dofPointVelocity(d, p) * u[d];
      const Vec3 v_simbody = toEigen(
          sys.mobilizedBody(link).findStationVelocityInGround(s, toSimTK(m.position_m)));
      worst = std::max(worst, (v - v_simbody).norm());
    }
  }
  std::printf("custom joints: point velocity vs Simbody station velocity: %.3g m/s\n", worst);
  EXPECT_LT(worst, 1e-12);
}

TEST(CustomJointSystem, WireJacobianMatchesCentralDifferencesOfLengths) {
  SomatoSystem sys(test::customLegModel());
  const Topology& t = sys.topology();
  StateWireKinematics kin(sys);
  std::mt19937 rng(21);
  SimTK::State s = sys.makeDefaultState();
  double worst = 0, largest = 0;
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = randomCoordinates(sys, rng);
    sys.setCoordinates(s, q);
    sys.system().realize(s, SimTK::Stage::Position);
    kin.compute(s, false);
    const Eigen::MatrixXd J = Eigen::MatrixXd(kin.data().J);
    const double h = 1e-6;
    for (int d = 0; d < t.ndof; ++d) {  // custom joints: u_d = dq_d/dt
      Eigen::VectorXd qp = q, qm = q;
      qp[d] += h;
      qm[d] -= h;
      sys.setCoordinates(s, qp);
      sys.system().realize(s, SimTK::Stage::Position);
      kin.computeLengths(s);
      const Eigen::VectorXd lp = kin.data().length_m;
      sys.setCoordinates(s, qm);
      sys.system().realize(s, SimTK::Stage::Position);
      kin.computeLengths(s);
      const Eigen::VectorXd fd = (lp - kin.data().length_m) / (2 * h);
      worst = std::max(worst, (fd - J.col(d)).cwiseAbs().maxCoeff());
      largest = std::max(largest, J.col(d).cwiseAbs().maxCoeff());
    }
  }
  std::printf("custom joints: J vs central differences: %.3g (largest |J| %.3g m)\n", worst,
              largest);
  EXPECT_GT(largest, 0.01);  // the wires do span the joints
  EXPECT_LT(worst, 1e-8);
}

TEST(CustomJointSystem, InverseDynamicsOfACustomPendulumMatchesLagrange) {
  SomatoSystem sys(test::customPendulumModel());
  const Model& m = sys.model();
  const Joint& J = m.joints[0];
  const Body& b = m.bodies[0];
  InverseDynamics id(sys);
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd tau;
  double worst = 0;
  for (double q : {-1.8, -1.0, -0.3, 0.0, 0.4}) {
    const double qd = 1.3 - q, qdd = 0.7 + 2 * q;
    sys.setCoordinates(s, Eigen::VectorXd::Constant(1, q));
    sys.setSpeeds(s, Eigen::VectorXd::Constant(1, qd));
    sys.system().realize(s, SimTK::Stage::Velocity);
    id.compute(s, Eigen::VectorXd::Constant(1, qdd), {}, tau);
    // COM c(q) = p(q) + Rz(q) r, r the COM in M (= the body frame): T = 1/2 (m |c'|^2 + Izz)
    // qd^2, V = -m g . c; tau = M qdd + m (c' . c'') qd^2 - m g . c'.
    const Vec3 r = b.com_B_m, ez = Vec3::UnitZ();
    const Vec3 Rr = Eigen::AngleAxisd(q, ez) * r;
    const Vec3 dp(J.translations[0].function.derivative(q, 1), J.translations[1].function.derivative(q, 1), 0);
    const Vec3 ddp(J.translations[0].function.derivative(q, 2), J.translations[1].function.derivative(q, 2), 0);
    const Vec3 dc = dp + ez.cross(Rr), ddc = ddp + ez.cross(ez.cross(Rr));
    const double M = b.mass_kg * dc.squaredNorm() + b.inertia_com_B_kgm2(2, 2);
    const double expected = M * qdd + b.mass_kg * dc.dot(ddc) * qd * qd -
                            b.mass_kg * m.gravity_m_per_s2.dot(dc);
    worst = std::max(worst, std::abs(tau[0] - expected));
  }
  std::printf("custom pendulum: inverse dynamics vs Lagrange: %.3g N m\n", worst);
  EXPECT_LT(worst, 1e-10);
}

/// Synthetic markers of `sys` at coordinates q.
Eigen::MatrixX3d markersAt(const SomatoSystem& sys, const Eigen::VectorXd& q) {
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, q);
  sys.system().realize(s, SimTK::Stage::Position);
  Eigen::MatrixX3d o(sys.model().markers.size(), 3);
  for (size_t i = 0; i < sys.model().markers.size(); ++i) {
    const Marker& m = sys.model().markers[i];
    o.row(i) = toEigen(sys.mobilizedBody(sys.topology().findLink(m.body))
                           .findStationLocationInGround(s, toSimTK(m.position_m)))
                   .transpose();
  }
  return o;
}

std::vector<std::string> markerNames(const Model& m) {
  std::vector<std::string> names;
  for (const Marker& k : m.markers) names.push_back(k.name);
  return names;
}

TEST(CustomJointSystem, MarkerIkRecoversCustomCoordinates) {
  SomatoSystem sys(test::customLegModel());
  std::mt19937 rng(31);
  for (IkSolver solver : {IkSolver::GaussNewton, IkSolver::Assembler}) {
    IkOptions opt;
    opt.solver = solver;
    // The Assembler's bounded optimiser (restrictQ of the clamped knee) stops at ~1e-5 m rms:
    // the clamping is tested below.
    opt.respect_ranges = solver == IkSolver::GaussNewton;
    MarkerIk ik(sys, markerNames(sys.model()), opt);
    EXPECT_EQ(ik.solvedDofCount(), 4);
    double worst = 0;
    std::uniform_real_distribution<double> U(-0.15, 0.15);
    for (int trial = 0; trial < 5; ++trial) {
      // A tracking start (the previous frame): 0.15 rad off in every coordinate. (The ankle's
      // polynomial is not monotonic, so a start far away may find another minimum.)
      const Eigen::VectorXd q = randomCoordinates(sys, rng);
      Eigen::VectorXd start = q;
      for (int d = 0; d < start.size(); ++d) start[d] += U(rng);
      SimTK::State s = sys.makeDefaultState();
      sys.setCoordinates(s, start);
      sys.system().realize(s, SimTK::Stage::Position);
      const IkFrameResult r = ik.solveFrame(markersAt(sys, q), s);
      EXPECT_TRUE(r.status.ok()) << r.status.message;
      worst = std::max(worst, (sys.getCoordinates(s) - q).cwiseAbs().maxCoeff());
    }
    std::printf("custom-joint IK (%s): max coordinate error %.3g\n", toString(solver), worst);
    EXPECT_LT(worst, 1e-7) << toString(solver);
  }
}

TEST(CustomJointSystem, MarkerIkKeepsClampedCoordinatesInRange) {
  SomatoSystem sys(test::customLegModel());
  const int knee = sys.topology().findCoordinate("knee_angle");
  const JointCoordinate& c = sys.model().joints[sys.model().findJoint("knee")].coordinates[0];
  ASSERT_TRUE(c.clamped);
  Eigen::VectorXd q = defaultCoordinates(sys.model(), sys.topology());
  q[knee] = c.max + 0.3;  // markers of a knee hyperextended beyond its range
  for (IkSolver solver : {IkSolver::GaussNewton, IkSolver::Assembler}) {
    IkOptions opt;
    opt.solver = solver;
    MarkerIk ik(sys, markerNames(sys.model()), opt);
    SimTK::State s = sys.makeDefaultState();
    const IkFrameResult r = ik.solveFrame(markersAt(sys, q), s);
    const double k = sys.getCoordinates(s)[knee];
    EXPECT_LE(k, c.max + 1e-9) << toString(solver);
    EXPECT_GT(k, c.max - 0.05) << toString(solver);  // pressed against the bound
    EXPECT_GT(r.rms_error_m, 1e-3) << toString(solver);  // the markers cannot be reached
    if (solver == IkSolver::GaussNewton) {
      EXPECT_EQ(r.ranges_active, 1);
    }
    // Unclamped, the same markers are fitted exactly.
    Model free_model = sys.model();
    free_model.joints[free_model.findJoint("knee")].coordinates[0].clamped = false;
    free_model.joints[free_model.findJoint("knee")].coordinates[0].max = 1.0;
    SomatoSystem free_sys(free_model);
    MarkerIk free_ik(free_sys, markerNames(free_model), opt);
    SimTK::State fs = free_sys.makeDefaultState();
    free_ik.solveFrame(markersAt(free_sys, q), fs);
    EXPECT_NEAR(free_sys.getCoordinates(fs)[knee], q[knee], 1e-4) << toString(solver);
  }
}

}  // namespace custom_joint_system_test
}  // namespace somato
