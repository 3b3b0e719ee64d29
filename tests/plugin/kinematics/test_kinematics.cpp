// Tests of plugin/src/kinematics/kinematics.cpp: wire lengths, the length Jacobian J and
// lengthening speeds on random models (every joint type, virtual links, via-points, cartilages)
// against finite differences and against Simbody's own force accounting.
#include <somato/plugin/kinematics/kinematics.h>

#include "random_model.h"
#include "test_support.h"

#include <Eigen/Geometry>
#include <random>

namespace somato {
namespace kinematics_test {

Mat3 skewExp(const Vec3& w) { return rotationFromVector(w); }

/// Pose coordinates moved by h along generalized speed `dof` (exactly the motion that
/// u = e_dof produces at first order: for rotations, R_FM <- exp(h [e_k]) R_FM in F).
Eigen::VectorXd moveAlongDof(const Topology& topo, const Eigen::VectorXd& c, int dof, double h) {
  Eigen::VectorXd out = c;
  const Link& L = topo.links[topo.dof_link[dof]];
  const int k = dof - L.dof_offset;
  const int o = L.coord_offset;
  if (L.type == JointType::Pin) {
    out[o] += h;
  } else if (k < 3) {
    const Mat3 R = skewExp(h * Vec3::Unit(k)) * rotationFromVector(c.segment<3>(o));
    out.segment<3>(o) = vectorFromRotation(R);
  } else {
    out[o + k] += h;  // free: p_FM in F (position coordinates follow the rotation vector)
  }
  return out;
}

struct Fixture {
  explicit Fixture(const test::RandomModelSpec& spec, unsigned seed)
      : system(test::makeRandomModel(spec, seed)), kin(system), rng(seed) {}
  Eigen::VectorXd randomCoordinates() {
    Eigen::VectorXd c = defaultCoordinates(system.model(), system.topology());
    std::normal_distribution<double> n(0, 0.4);
    for (const Link& L : system.topology().links) {
      if (L.type == JointType::Pin) c[L.coord_offset] += n(rng);
      if (L.type == JointType::Ball || L.type == JointType::Free)
        c.segment<3>(L.coord_offset) = test::randomRotationVector(rng, 3.0);
      if (L.type == JointType::Free)
        for (int a = 3; a < 6; ++a) c[L.coord_offset + a] += 0.1 * n(rng);
    }
    return c;
  }
  Eigen::VectorXd lengthsAt(const Eigen::VectorXd& c) {
    SimTK::State s = system.makeDefaultState();
    system.setCoordinates(s, c);
    system.system().realize(s, SimTK::Stage::Position);
    kin.computeLengths(s);
    return kin.data().length_m;
  }
  SomatoSystem system;
  StateWireKinematics kin;
  std::mt19937 rng;
};

class KinematicsRandom : public ::testing::TestWithParam<unsigned> {};

TEST_P(KinematicsRandom, JacobianMatchesCentralDifferencesAlongEachSpeed) {
  Fixture f({}, GetParam());
  const Topology& topo = f.system.topology();
  const int nl = f.kin.paths().size();
  for (int pose = 0; pose < 4; ++pose) {
    const Eigen::VectorXd c = f.randomCoordinates();
    SimTK::State s = f.system.makeDefaultState();
    f.system.setCoordinates(s, c);
    f.system.system().realize(s, SimTK::Stage::Position);
    f.kin.compute(s, false);
    const Eigen::MatrixXd J = Eigen::MatrixXd(f.kin.data().J);
    const Eigen::VectorXd l0 = f.kin.data().length_m;
    const double h = 1e-5;
    int checked = 0;
    for (int d = 0; d < topo.ndof; ++d) {
      const Eigen::VectorXd fd =
          (f.lengthsAt(moveAlongDof(topo, c, d, h)) - f.lengthsAt(moveAlongDof(topo, c, d, -h))) /
          (2 * h);
      for (int i = 0; i < nl; ++i) {
        ASSERT_LE(std::abs(fd[i] - J(i, d)), 1e-6 * (std::abs(J(i, d)) + 1e-3))
            << "path " << f.kin.paths().names()[i] << " dof " << topo.dof_names[d]
            << " J=" << J(i, d) << " fd=" << fd[i];
        ++checked;
      }
    }
    EXPECT_EQ(checked, nl * topo.ndof);
    // The lengths themselves: sum of segment lengths, from independently computed points.
    for (int i = 0; i < nl; ++i) {
      double l = 0;
      const auto& pts = f.kin.paths().points(i);
      for (size_t k = 1; k < pts.size(); ++k) {
        auto at = [&](const WirePaths::Point& p) {
          const SimTK::Vec3 g = f.system.mobilizedBody(p.link).findStationLocationInGround(
              s, SimTK::Vec3(p.p_L_m.x(), p.p_L_m.y(), p.p_L_m.z()));
          return Vec3(g[0], g[1], g[2]);
        };
        l += (at(pts[k]) - at(pts[k - 1])).norm();
      }
      EXPECT_NEAR(l0[i], l, 1e-14);
    }
  }
}

TEST_P(KinematicsRandom, SparsityTouchesOnlyDofsBelowTheCommonAncestor) {
  Fixture f({}, GetParam());
  const Topology& topo = f.system.topology();
  for (int i = 0; i < f.kin.paths().size(); ++i) {
    const auto& pts = f.kin.paths().points(i);
    int lca = pts[0].link;
    for (const auto& p : pts) lca = topo.commonAncestor(lca, p.link);
    for (int d : f.kin.paths().dofsOf(i)) {
      const int link = topo.dof_link[d];
      EXPECT_NE(link, lca);
      EXPECT_TRUE(topo.isAncestorOrSelf(lca, link));
      bool above_a_point = false;
      for (const auto& p : pts) above_a_point |= topo.isAncestorOrSelf(link, p.link);
      EXPECT_TRUE(above_a_point) << topo.dof_names[d];
    }
  }
  // And a DOF outside the pattern really has zero effect on the length (checked by the
  // finite-difference test above, which compares every entry including structural zeros).
}

TEST_P(KinematicsRandom, VirtualWorkMatchesSimbodyForces) {
  Fixture f({}, GetParam());
  std::uniform_real_distribution<double> T(0, 1000);
  for (int pose = 0; pose < 4; ++pose) {
    SimTK::State s = f.system.makeDefaultState();
    f.system.setCoordinates(s, f.randomCoordinates());
    f.system.system().realize(s, SimTK::Stage::Position);
    f.kin.compute(s, false);
    Eigen::VectorXd tension(f.kin.paths().size());
    for (int i = 0; i < tension.size(); ++i) tension[i] = T(f.rng);
    const Eigen::VectorXd tau_simbody = f.kin.generalizedForcesFromTensions(s, tension);
    const Eigen::VectorXd tau_J = -(f.kin.data().J.transpose() * tension);
    ASSERT_EQ(tau_simbody.size(), tau_J.size());
    const double scale = tau_simbody.cwiseAbs().maxCoeff();
    EXPECT_GT(scale, 1.0);
    EXPECT_LE((tau_simbody - tau_J).cwiseAbs().maxCoeff(), 1e-9 * scale);
  }
}

// Lengthening speed l̇ = J u against the finite difference of l along Simbody's own
// q̇ = N(q) u (quaternions integrated by Simbody's kinematic map, not by our axes).
TEST_P(KinematicsRandom, LengtheningSpeedMatchesFiniteDifferenceAlongSimbodyQdot) {
  Fixture f({}, GetParam());
  std::normal_distribution<double> n(0, 1);
  for (int pose = 0; pose < 4; ++pose) {
    SimTK::State s = f.system.makeDefaultState();
    f.system.setCoordinates(s, f.randomCoordinates());
    Eigen::VectorXd u(f.system.ndof());
    for (int i = 0; i < u.size(); ++i) u[i] = n(f.rng);
    f.system.setSpeeds(s, u);
    f.system.system().realize(s, SimTK::Stage::Velocity);
    f.kin.compute(s, true);
    const Eigen::VectorXd ldot = f.kin.data().lengthening_speed_m_per_s;
    EXPECT_LE((ldot - Eigen::VectorXd(f.kin.data().J * u)).norm(), 1e-15 * (1 + ldot.norm()));

    SimTK::Vector qdot;
    f.system.matter().multiplyByN(s, false, s.getU(), qdot);
    const SimTK::Vector q0 = s.getQ();
    const double h = 1e-6;
    auto lengthAt = [&](double t) {
      SimTK::State st = s;
      st.updQ() = q0 + t * qdot;  // central difference: quaternion norm changes only O(t^2)
      f.system.system().realize(st, SimTK::Stage::Position);
      f.kin.computeLengths(st);
      return Eigen::VectorXd(f.kin.data().length_m);
    };
    const Eigen::VectorXd fd = (lengthAt(h) - lengthAt(-h)) / (2 * h);
    for (int i = 0; i < fd.size(); ++i)
      EXPECT_NEAR(fd[i], ldot[i], 1e-6 * (std::abs(ldot[i]) + 1e-3)) << f.kin.paths().names()[i];
  }
}

// l̇ along a smooth trajectory of pose coordinates c(t): speeds derived from the motion
// (w_FM from R(t+h) R(t-h)^T, v_FM and angle rates by central differences), l(t) differenced.
TEST_P(KinematicsRandom, LengtheningSpeedAlongSmoothTrajectory) {
  Fixture f({}, GetParam());
  const Topology& topo = f.system.topology();
  const Eigen::VectorXd c0 = f.randomCoordinates();
  Eigen::VectorXd amp(topo.ncoord), freq(topo.ncoord);
  std::uniform_real_distribution<double> U(0.2, 2.0);
  for (int i = 0; i < topo.ncoord; ++i) {
    amp[i] = 0.3 * U(f.rng);
    freq[i] = U(f.rng);
  }
  auto coords = [&](double t) {
    Eigen::VectorXd c = c0;
    for (int i = 0; i < topo.ncoord; ++i) c[i] += amp[i] * std::sin(freq[i] * t);
    return c;
  };
  const double h = 1e-5;
  for (double t : {0.1, 0.7, 1.3}) {
    const Eigen::VectorXd cp = coords(t + h), cm = coords(t - h), c = coords(t);
    Eigen::VectorXd u(topo.ndof);
    for (const Link& L : topo.links) {
      const int o = L.coord_offset, d = L.dof_offset;
      if (L.type == JointType::Pin) u[d] = (cp[o] - cm[o]) / (2 * h);
      if (L.type == JointType::Ball || L.type == JointType::Free) {
        const Mat3 dR =
            rotationFromVector(cp.segment<3>(o)) * rotationFromVector(cm.segment<3>(o)).transpose();
        u.segment<3>(d) = vectorFromRotation(dR) / (2 * h);
      }
      if (L.type == JointType::Free)
        u.segment<3>(d + 3) = (cp.segment<3>(o + 3) - cm.segment<3>(o + 3)) / (2 * h);
    }
    SimTK::State s = f.system.makeDefaultState();
    f.system.setCoordinates(s, c);
    f.system.setSpeeds(s, u);
    f.system.system().realize(s, SimTK::Stage::Velocity);
    f.kin.compute(s, true);
    const Eigen::VectorXd ldot = f.kin.data().lengthening_speed_m_per_s;
    const Eigen::VectorXd fd = (f.lengthsAt(cp) - f.lengthsAt(cm)) / (2 * h);
    for (int i = 0; i < fd.size(); ++i)
      EXPECT_NEAR(fd[i], ldot[i], 1e-6 * (std::abs(ldot[i]) + 1e-3)) << f.kin.paths().names()[i];
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, KinematicsRandom, ::testing::Values(1u, 2u, 3u, 4u, 5u));

TEST(Kinematics, ComputeDoesNotReallocateTheJacobian) {
  SomatoSystem sys(test::makeRandomModel({}, 11));
  StateWireKinematics kin(sys);
  SimTK::State s = sys.makeDefaultState();
  kin.compute(s);
  const double* values = kin.data().J.valuePtr();
  const auto nnz = kin.data().J.nonZeros();
  kin.compute(s);
  EXPECT_EQ(values, kin.data().J.valuePtr());
  EXPECT_EQ(nnz, kin.data().J.nonZeros());
  EXPECT_EQ(nnz, kin.paths().jacobianPattern().nonZeros());
}

TEST(Kinematics, RejectsWrongTensionCount) {
  SomatoSystem sys(test::makeRandomModel({}, 12));
  StateWireKinematics kin(sys);
  SimTK::State s = sys.makeDefaultState();
  EXPECT_THROW(kin.generalizedForcesFromTensions(s, Eigen::VectorXd::Zero(1)),
               std::invalid_argument);
}

}  // namespace kinematics_test
}  // namespace somato
