// Pose-dependent wire paths on Simbody states (core/paths/wrapping.h, wire_kinematics.h):
// J against central differences of the lengths through SomatoSystem's coordinates, and the
// force element's generalized forces against -J^T T, StateWireKinematics'
// generalizedForcesFromTensions and what Simbody collects at Stage::Dynamics (virtual work:
// forces at the current path points, tangent points included, plus the moving points'
// generalized forces); the clear error with virtual links.
#include <somato/plugin/forces/forces.h>
#include <somato/plugin/kinematics/kinematics.h>

#include <cstdio>
#include <random>

#include "test_support.h"
#include "wrap_leg_model.h"

namespace somato {
namespace pose_dependent_paths_test {

/// ground -> pin "knee" (Z) -> "shank" -> pin "ankle" (X, at (0, -0.4, 0)) -> "foot", with
/// wires over a sphere, a cylinder and an ellipsoid on the shank, one with a conditional and a
/// moving point, and a cartilage.
Model leg() {
  using S = WrapSurface::Shape;
  Model m = test::wrapLegModel();
  const auto surface = test::wrapSurface;
  m.wrap_surfaces = {
      surface("ball", "shank", S::Sphere, Vec3(0.04, 0, 0), Vec3(0.03, -0.2, 0), Vec3::Zero(),
              "all"),
      surface("drum", "shank", S::Cylinder, Vec3(0.035, 0.2, 0), Vec3(0.03, -0.2, 0),
              Vec3(0.3, 0.2, 0), "+x"),
      surface("egg", "shank", S::Ellipsoid, Vec3(0.05, 0.08, 0.04), Vec3(0.03, -0.2, 0),
              Vec3(0.1, 0.2, 0.3), "all")};
  for (const char* s : {"ball", "drum", "egg"}) {
    Wire w;
    w.name = std::string("over_") + s;
    w.kind = WireKind::Ligament;
    w.points = {{"ground", Vec3(0.06, 0.2, 0.01)}, {"foot", Vec3(0.05, -0.1, 0.03)}};
    w.wraps.push_back({s, -1, -1});
    w.stiffness_N_per_m = 5e4;
    w.slack_length_m = 0.5;
    m.wires.push_back(w);
  }
  Wire c;
  c.name = "cond_moving";
  c.kind = WireKind::Ligament;
  AttachmentPoint cond("shank", Vec3(0.09, -0.15, 0.01));
  cond.condition_coordinate = "knee.angle";
  cond.condition_min = -0.1;
  cond.condition_max = 0.1;
  AttachmentPoint mov("shank", Vec3(0.07, -0.3, 0.0));
  mov.moving = MovingPoint{};
  mov.moving->coordinate = {"knee.angle", "ankle.angle", ""};
  mov.moving->function[0] = ScalarFunction::polynomial({-0.03, 0.02, 0.07});
  mov.moving->function[1] = ScalarFunction::naturalCubicSpline({-1, 0, 1}, {-0.33, -0.3, -0.28});
  c.points = {{"ground", Vec3(0.06, 0.2, 0.01)}, cond, mov, {"foot", Vec3(0.05, -0.1, 0.03)}};
  c.wraps.push_back({"ball", 2, 3});
  c.stiffness_N_per_m = 5e4;
  c.slack_length_m = 0.5;
  m.wires.push_back(c);
  Cartilage k;
  k.name = "pad";
  k.a = {"shank", Vec3(0, -0.38, 0)};
  k.b = {"foot", Vec3(0, 0.02, 0)};
  k.stiffness_N_per_m = 1e4;
  k.rest_length_m = 0.03;
  k.contact_area_m2 = 1e-3;
  m.cartilages.push_back(k);
  return m;
}

const std::vector<std::pair<double, double>> kPoses = {
    {0.0, 0.05}, {0.15, -0.2}, {-0.2, 0.3}, {0.3, 0.25}, {-0.3, -0.35}};

SimTK::State stateAt(const SomatoSystem& sys, double knee, double ankle, double uk = 0,
                     double ua = 0) {
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd c(2);
  c << knee, ankle;
  sys.setCoordinates(s, c);
  Eigen::VectorXd u(2);
  u << uk, ua;
  sys.setSpeeds(s, u);
  sys.system().realize(s, SimTK::Stage::Velocity);
  return s;
}

TEST(PoseDependentPathsOnSimbody, JacobianAndSpeedsMatchFiniteDifferences) {
  SomatoSystem sys(leg());
  StateWireKinematics kin(sys);
  const double h = 1e-6;
  double worst = 0, worst_speed = 0;
  for (const auto& [a, b] : kPoses) {
    SimTK::State s = stateAt(sys, a, b, 0.7, -0.4);
    kin.compute(s, true);
    const Eigen::MatrixXd J(kin.data().J);
    const Eigen::VectorXd ldot = kin.data().lengthening_speed_m_per_s;
    Eigen::VectorXd fd_speed = Eigen::VectorXd::Zero(J.rows());
    for (int d = 0; d < 2; ++d) {
      auto lengths = [&](double sign) {
        SimTK::State t = stateAt(sys, a + sign * h * (d == 0), b + sign * h * (d == 1));
        kin.computeLengths(t);
        return Eigen::VectorXd(kin.data().length_m);
      };
      const Eigen::VectorXd fd = (lengths(1) - lengths(-1)) / (2 * h);
      worst = std::max(worst, (fd - J.col(d)).cwiseAbs().maxCoeff());
      fd_speed += fd * (d == 0 ? 0.7 : -0.4);
    }
    worst_speed = std::max(worst_speed, (fd_speed - ldot).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-7);
  EXPECT_LT(worst_speed, 1e-7);
  std::printf("Simbody states: largest |J - central difference| = %.3g m/rad, speeds %.3g m/s\n",
              worst, worst_speed);
}

TEST(PoseDependentPathsOnSimbody, ForceElementDoesVirtualWork) {
  SomatoSystem sys(leg());
  std::vector<PathForceParameters> params;
  {
    SimTK::State s0 = sys.makeDefaultState();
    StateWireKinematics k0(sys);
    k0.computeLengths(s0);
    params = resolveForceParameters(sys.model(), k0.data().length_m);
    for (PathForceParameters& p : params) p.slack_length_m *= 0.9;  // all taut
  }
  WireForceElement forces(sys, params);
  sys.updSystem().realizeTopology();
  StateWireKinematics kin(sys);
  double worst_j = 0, worst_simbody = 0, worst_collected = 0;
  for (const auto& [a, b] : kPoses) {
    SimTK::State s = stateAt(sys, a, b, 0.3, 0.2);
    Eigen::VectorXd l, ldot, tp, t;
    forces.evaluate(s, l, ldot, tp, t);
    kin.compute(s, true);
    EXPECT_LT((l - kin.data().length_m).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LT((ldot - kin.data().lengthening_speed_m_per_s).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_GT(t.head(4).minCoeff(), 1.0);  // every wire taut
    const Eigen::VectorXd tau = forces.generalizedForces(s);
    const Eigen::VectorXd tau_j = -(Eigen::MatrixXd(kin.data().J).transpose() * t);
    const Eigen::VectorXd tau_s = kin.generalizedForcesFromTensions(s, t);
    const double scale = 1 + tau_j.cwiseAbs().maxCoeff();
    worst_j = std::max(worst_j, (tau - tau_j).cwiseAbs().maxCoeff() / scale);
    worst_simbody = std::max(worst_simbody, (tau - tau_s).cwiseAbs().maxCoeff() / scale);
    auto collected = [&](bool disabled) {
      SimTK::State c = s;
      forces.setDisabled(c, disabled);
      sys.system().realize(c, SimTK::Stage::Dynamics);
      SimTK::Vector f;
      sys.matter().multiplyBySystemJacobianTranspose(
          c, sys.system().getRigidBodyForces(c, SimTK::Stage::Dynamics), f);
      f += sys.system().getMobilityForces(c, SimTK::Stage::Dynamics);
      return f;
    };
    const SimTK::Vector on = collected(false), off = collected(true);
    for (int i = 0; i < tau.size(); ++i)
      worst_collected = std::max(worst_collected, std::abs(on[i] - off[i] - tau[i]) / scale);
    // Linearisation: K = J^T diag(k) J with the core's J.
    Eigen::MatrixXd K, C;
    forces.tensionLinearization(s, K, C);
    const Eigen::MatrixXd J(kin.data().J);
    Eigen::VectorXd kd(J.rows());
    for (int i = 0; i < J.rows(); ++i) kd[i] = params[i].stiffness_N_per_m;
    const Eigen::MatrixXd K_ref = J.transpose() * kd.asDiagonal() * J;
    EXPECT_LT((K - K_ref).cwiseAbs().maxCoeff(), 1e-9 * (1 + K_ref.cwiseAbs().maxCoeff()));
  }
  EXPECT_LT(worst_j, 1e-13);
  EXPECT_LT(worst_simbody, 1e-12);
  EXPECT_LT(worst_collected, 1e-12);
  std::printf("virtual work (relative): element vs -J^T T %.3g, vs Simbody stations %.3g, vs "
              "collected %.3g\n", worst_j, worst_simbody, worst_collected);
}

TEST(PoseDependentPathsOnSimbody, VirtualLinksAreAClearError) {
  // The force element balancing a quasi-static link (one of the paths model's virtual links
  // that the Simbody system lacks) that a wrapped wire touches.
  SomatoSystem sys(leg());
  Model paths_model = leg();
  VirtualLink v;
  v.name = "patella";
  v.parent = "shank";
  paths_model.virtual_links.push_back(v);
  paths_model.wires[0].points[1] = {"patella", Vec3(0.02, 0, 0)};
  std::vector<PathForceParameters> params(paths_model.wires.size() + paths_model.cartilages.size());
  try {
    WireForceElement forces(sys, paths_model, params);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("over_ball"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not supported with virtual links"), std::string::npos)
        << e.what();
  }
}

}  // namespace pose_dependent_paths_test
}  // namespace somato
