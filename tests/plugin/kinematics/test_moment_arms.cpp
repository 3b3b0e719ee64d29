// Tests of plugin/moment_arms.cpp: moment arms against closed forms and central finite
// differences of the lengths (every path x every pose coordinate of the example models), and
// body world poses against the joint chain composed by hand.
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/moment_arms.h>

#include "test_support.h"

#include <cmath>
#include <cstdio>

namespace somato {
namespace moment_arms_test {

using test::modelPath;

// A pin about Z at the origin; a wire from the ground point (0, a, 0) to the arm's point
// (0, -b, 0). After rotating by theta: l^2 = a^2 + b^2 + 2ab cos(theta), and the moment arm
// -dl/dtheta = ab sin(theta) / l (the distance from the axis to the wire's line).
const char* kPinModel = R"(<somato_model version="1" name="pin">
  <body name="arm" mass="1" inertia="0.01 0.01 0.01"/>
  <body name="slider" mass="1" inertia="0.01 0.01 0.01"/>
  <joint name="hinge" type="pin" parent="ground" child="arm" axis="0 0 1"/>
  <joint name="float" type="free" parent="ground" child="slider">
    <default pos="0.3 0.4 0"/>
  </joint>
  <wire name="w" kind="muscle">
    <point body="ground" pos="0 0.25 0"/>
    <point body="arm" pos="0 -0.1 0"/>
  </wire>
  <wire name="spring" kind="ligament">
    <point body="ground" pos="0 0 0"/>
    <point body="slider" pos="0 0 0"/>
  </wire>
</somato_model>)";

TEST(MomentArms, PinClosedForm) {
  SomatoSystem sys(parseModel(kPinModel, "pin.xml"));
  MomentArms ma(sys);
  const Topology& t = sys.topology();
  const int c = findSweepCoordinate(t, "hinge.angle");
  ASSERT_GE(c, 0);
  EXPECT_EQ(findSweepCoordinate(t, "hinge.angle"), t.findCoordinate("hinge.angle"));
  const double a = 0.25, b = 0.1;
  const MomentArmSweep s =
      ma.sweep(sys.model().findWire("w"), c, defaultCoordinates(sys.model(), t), -2.5, 2.5, 11);
  ASSERT_EQ(s.size(), 11u);
  EXPECT_DOUBLE_EQ(s.front().coordinate, -2.5);
  EXPECT_DOUBLE_EQ(s.back().coordinate, 2.5);
  for (const MomentArmSample& x : s) {
    const double l = std::sqrt(a * a + b * b + 2 * a * b * std::cos(x.coordinate));
    EXPECT_NEAR(x.length_m, l, 1e-14);
    EXPECT_NEAR(x.moment_arm_m, a * b * std::sin(x.coordinate) / l, 1e-14) << x.coordinate;
  }
  // Free joint position: l = |p|, -dl/dp_x = -p_x / l (dimensionless).
  const int px = findSweepCoordinate(t, "float.vx");
  ASSERT_EQ(px, t.findCoordinate("float.px"));
  EXPECT_FALSE(isRotationalCoordinate(t, px));
  EXPECT_TRUE(isRotationalCoordinate(t, c));
  EXPECT_TRUE(isRotationalCoordinate(t, t.findCoordinate("float.rz")));
  const MomentArmSweep p =
      ma.sweep(sys.model().findWire("spring"), px, defaultCoordinates(sys.model(), t), 0.3, 0.9, 4);
  for (const MomentArmSample& x : p) {
    const double l = std::hypot(x.coordinate, 0.4);
    EXPECT_NEAR(x.length_m, l, 1e-14);
    EXPECT_NEAR(x.moment_arm_m, -x.coordinate / l, 1e-14);
  }
}

TEST(MomentArms, NamesAndBadArguments) {
  SomatoSystem sys(loadModel(modelPath("arm_biceps.xml")));
  const Topology& t = sys.topology();
  EXPECT_EQ(findSweepCoordinate(t, "shoulder.wz"), t.findCoordinate("shoulder.rz"));
  EXPECT_EQ(findSweepCoordinate(t, "shoulder.rx"), t.findCoordinate("shoulder.rx"));
  EXPECT_EQ(findSweepCoordinate(t, "vl_biceps_split.vy"), t.findCoordinate("vl_biceps_split.py"));
  EXPECT_EQ(findSweepCoordinate(t, "elbow.flexion"), -1);
  EXPECT_EQ(findSweepCoordinate(t, "nothing"), -1);
  MomentArms ma(sys);
  MomentArmsWorkspace ws(ma);
  const Eigen::VectorXd q0 = defaultCoordinates(sys.model(), t);
  EXPECT_THROW(ma.sweep(-1, 0, q0, 0, 1, 3), std::out_of_range);
  EXPECT_THROW(ma.sweep(ma.paths().size(), 0, q0, 0, 1, 3), std::out_of_range);
  EXPECT_THROW(ma.sweep(0, t.ncoord, q0, 0, 1, 3), std::out_of_range);
  EXPECT_THROW(ma.sweep(0, 0, q0, 0, 1, 0), std::invalid_argument);
  EXPECT_THROW(ma.compute(Eigen::VectorXd::Zero(2), 0, ws), std::invalid_argument);
  const MomentArmSweep one = ma.sweep(0, 0, q0, 0.25, 9, 1);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].coordinate, 0.25);
}

// Every path x every pose coordinate, at a general pose (ball rotation vectors not along any
// axis, so du/dq is not a unit vector): analytic -J du/dq against a central difference of the
// lengths. The truncation error of the difference is O(h^2 l''') ~ 1e-10 m.
// Virtual links fixed (their coordinates are part of q): the partial derivative.
void checkAgainstFiniteDifferences(const std::string& file, unsigned seed) {
  SCOPED_TRACE(file);
  SomatoSystem sys(loadModel(modelPath(file)));
  const Topology& t = sys.topology();
  MomentArmOptions fixed;
  fixed.virtual_links = VirtualLinkMode::Fixed;
  MomentArms ma(sys, fixed);
  MomentArmsWorkspace ws(ma);
  Eigen::VectorXd q = defaultCoordinates(sys.model(), t);
  std::srand(seed);
  for (int c = 0; c < t.ncoord; ++c)
    q[c] += (isRotationalCoordinate(t, c) ? 0.6 : 0.02) * (2.0 * std::rand() / RAND_MAX - 1);
  const double h = 1e-6;
  double worst = 0, largest = 0;
  for (int c = 0; c < t.ncoord; ++c) {
    ma.compute(q, c, ws);
    const Eigen::VectorXd r = ws.moment_arm_m();
    Eigen::VectorXd qp = q, qm = q;
    qp[c] += h;
    qm[c] -= h;
    ma.compute(qp, c, ws);
    const Eigen::VectorXd lp = ws.length_m();
    ma.compute(qm, c, ws);
    const Eigen::VectorXd fd = -(lp - ws.length_m()) / (2 * h);
    for (int i = 0; i < r.size(); ++i) {
      EXPECT_NEAR(r[i], fd[i], 1e-7) << t.coordinate_names[c] << " path " << i;
      worst = std::max(worst, std::abs(r[i] - fd[i]));
      largest = std::max(largest, std::abs(r[i]));
    }
  }
  EXPECT_GT(largest, 0.01);  // the check is not vacuous: some moment arms are centimetres
  ::testing::Test::RecordProperty("worst_abs_error_m_" + file, std::to_string(worst));
  std::printf("%s: worst |analytic - fd| = %.3g m, largest moment arm %.3g m\n", file.c_str(),
              worst, largest);
}

TEST(MomentArms, MatchFiniteDifferencesOfTheLengths) {
  checkAgainstFiniteDifferences("arm_biceps.xml", 1);
  checkAgainstFiniteDifferences("elbow_ligaments.xml", 2);
  checkAgainstFiniteDifferences("leg_cartilage.xml", 3);
  checkAgainstFiniteDifferences("pectoralis.xml", 4);
}

// Balanced virtual links (the default): the moment arm is the total derivative of the length
// with the links re-balanced. Checked against central differences of the lengths, each side
// re-balanced by a separate VirtualLinkBalance (tight tolerance), for every path and every
// skeletal coordinate at a general skeletal pose. h = 1e-4 rad: truncation error
// O(h^2 d3l/dq3) ~ 1e-9 m.
struct BalancedCheck {
  double worst = 0, largest_link_effect = 0;
  int compared = 0;
};
BalancedCheck checkBalancedAgainstFiniteDifferences(const SomatoSystem& sys,
                                                    const Eigen::VectorXd& q,
                                                    const std::vector<int>& coordinates,
                                                    double tol) {
  const Topology& t = sys.topology();
  MomentArmOptions opt;
  opt.balance.tolerance_N = 1e-11;
  MomentArms ma(sys, opt);
  MomentArmsWorkspace ws(ma);
  MomentArmOptions fixed_opt;
  fixed_opt.virtual_links = VirtualLinkMode::Fixed;
  MomentArms fixed(sys, fixed_opt);
  MomentArmsWorkspace fixed_ws(fixed);
  EXPECT_TRUE(ma.balanced());
  EXPECT_FALSE(fixed.balanced());
  VirtualLinkOptions vo;
  vo.tolerance_N = 1e-11;
  VirtualLinkBalance vl(sys, vo);
  SimTK::State s = sys.makeDefaultState();
  StateWireKinematics kin(sys);
  // Lengths at skeletal pose qq with the links re-balanced, starting from the links in warm.
  auto balancedLengths = [&](const Eigen::VectorXd& qq, const Eigen::VectorXd& warm) {
    Eigen::VectorXd c = warm;
    for (const Link& L : t.links)
      if (!L.is_virtual)
        c.segment(L.coord_offset, L.coord_count) = qq.segment(L.coord_offset, L.coord_count);
    sys.setCoordinates(s, c);
    const VirtualLinkReport st = vl.solvePoses(s);
    EXPECT_TRUE(st.ok()) << st.status.message;
    kin.computeLengths(s);
    return Eigen::VectorXd(kin.data().length_m);
  };
  BalancedCheck out;
  const double h = 1e-4;
  for (int c : coordinates) {
    ma.compute(q, c, ws);
    EXPECT_TRUE(ws.status().ok()) << ws.status().status.message;
    const Eigen::VectorXd r = ws.moment_arm_m(), warm = ws.coordinates();
    // The same pose with the links held where the balance put them: the partial derivative.
    fixed.compute(warm, c, fixed_ws);
    Eigen::VectorXd qp = q, qm = q;
    qp[c] += h;
    qm[c] -= h;
    const Eigen::VectorXd fd = -(balancedLengths(qp, warm) - balancedLengths(qm, warm)) / (2 * h);
    for (int i = 0; i < r.size(); ++i) {
      EXPECT_NEAR(r[i], fd[i], tol) << t.coordinate_names[c] << " path " << i;
      out.worst = std::max(out.worst, std::abs(r[i] - fd[i]));
      out.largest_link_effect =
          std::max(out.largest_link_effect, std::abs(r[i] - fixed_ws.moment_arm_m()[i]));
      ++out.compared;
    }
  }
  return out;
}

TEST(MomentArms, BalancedVirtualLinksMatchFiniteDifferencesOfRebalancedLengths) {
  for (const char* file : {"arm_biceps.xml", "elbow_ligaments.xml"}) {
    SCOPED_TRACE(file);
    SomatoSystem sys(loadModel(modelPath(file)));
    const Topology& t = sys.topology();
    Eigen::VectorXd q = defaultCoordinates(sys.model(), t);
    std::srand(7);
    std::vector<int> skeletal;
    for (const Link& L : t.links)
      if (!L.is_virtual)
        for (int k = 0; k < L.coord_count; ++k) {
          const int c = L.coord_offset + k;
          skeletal.push_back(c);
          q[c] += (isRotationalCoordinate(t, c) ? 0.4 : 0.01) * (2.0 * std::rand() / RAND_MAX - 1);
        }
    const BalancedCheck b = checkBalancedAgainstFiniteDifferences(sys, q, skeletal, 1e-7);
    std::printf(
        "%s balanced: %d comparisons, worst |analytic - fd| = %.3g m; largest change vs "
        "links fixed %.3g m\n",
        file, b.compared, b.worst, b.largest_link_effect);
    EXPECT_GT(b.largest_link_effect, 1e-4);  // the links' motion matters: not a vacuous check
  }
}

// With balanced links the biceps long head alone (which ends on the junction link) has an
// elbow flexion moment arm over the range; with the link fixed to the humerus it has none.
TEST(MomentArms, BalancedBicepsUnitFlexesTheElbow) {
  SomatoSystem sys(loadModel(modelPath("arm_biceps.xml")));
  const Topology& t = sys.topology();
  MomentArms balanced(sys);
  MomentArmOptions fixed_opt;
  fixed_opt.virtual_links = VirtualLinkMode::Fixed;
  MomentArms fixed(sys, fixed_opt);
  const int c = t.findCoordinate("elbow.angle");
  const int head = sys.model().findWire("biceps_long_head");
  const Eigen::VectorXd q0 = defaultCoordinates(sys.model(), t);
  const MomentArmSweep b = balanced.sweep(head, c, q0, 0, 2.0, 11);
  const MomentArmSweep f = fixed.sweep(head, c, q0, 0, 2.0, 11);
  // The muscle-tendon unit: the head, the tendon to the split, the tendon to the radius.
  MomentArmSweep unit = b;
  for (const char* w : {"biceps_tendon", "biceps_tendon_radius"}) {
    const MomentArmSweep s = balanced.sweep(sys.model().findWire(w), c, q0, 0, 2.0, 11);
    for (size_t k = 0; k < s.size(); ++k) unit[k].moment_arm_m += s[k].moment_arm_m;
  }
  for (size_t k = 0; k < b.size(); ++k) {
    std::printf("  elbow %.2f rad: biceps long head %.2f mm balanced (unit %.2f mm), %.2f mm "
                "fixed\n",
                b[k].coordinate, 1e3 * b[k].moment_arm_m, 1e3 * unit[k].moment_arm_m,
                1e3 * f[k].moment_arm_m);
    // The links anchored near their authored places (virtual_links.h): the head alone barely
    // moves with the elbow; the unit flexes it over the range.
    EXPECT_LT(std::abs(b[k].moment_arm_m), 0.001) << b[k].coordinate;
    EXPECT_GT(unit[k].moment_arm_m, 0.01) << b[k].coordinate;  // flexor over the range
    EXPECT_EQ(f[k].moment_arm_m, 0) << f[k].coordinate;         // link fixed to the humerus
  }
}

// At the default pose (rotation vectors zero) the moment arm about a ball coordinate is
// exactly minus the J column of the matching DOF.
TEST(MomentArms, EqualMinusJacobianColumnAtZeroRotation) {
  SomatoSystem sys(loadModel(modelPath("arm_biceps.xml")));
  const Topology& t = sys.topology();
  MomentArmOptions fixed;  // the links at their default pose: J's own column
  fixed.virtual_links = VirtualLinkMode::Fixed;
  MomentArms ma(sys, fixed);
  MomentArmsWorkspace ws(ma);
  const Eigen::VectorXd q0 = defaultCoordinates(sys.model(), t);
  const int c = t.findCoordinate("shoulder.rz"), d = t.findDof("shoulder.wz");
  ma.compute(q0, c, ws);
  const Eigen::MatrixXd J = Eigen::MatrixXd(ws.kinematics().data().J);
  for (int i = 0; i < J.rows(); ++i) EXPECT_DOUBLE_EQ(ws.moment_arm_m()[i], -J(i, d));
  // The brachialis flexes the elbow (shortens as the angle grows): about 1.2 cm in extension
  // by construction of the model file.
  ma.compute(q0, t.findCoordinate("elbow.angle"), ws);
  const double r = ws.moment_arm_m()[sys.model().findWire("brachialis")];
  EXPECT_GT(r, 0.008);
  EXPECT_LT(r, 0.02);
}

// Body poses: humerus at the shoulder centre with R_GB = R_FM(shoulder); ulna at the elbow
// centre with R = R_shoulder Rz(elbow) (arm_biceps.xml: identity joint-frame rotations).
TEST(MomentArms, BodyPosesComposeTheJointChain) {
  SomatoSystem sys(loadModel(modelPath("arm_biceps.xml")));
  const Topology& t = sys.topology();
  Eigen::VectorXd q = defaultCoordinates(sys.model(), t);
  const Vec3 r_sh(0.3, -0.5, 0.7);
  q.segment<3>(t.findCoordinate("shoulder.rx")) = r_sh;
  const double elbow = 1.1;
  q[t.findCoordinate("elbow.angle")] = elbow;
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, q);
  sys.system().realize(s, SimTK::Stage::Position);
  std::vector<Mat3> R;
  std::vector<Vec3> p;
  computeBodyPoses(sys, s, R, p);
  ASSERT_EQ(R.size(), sys.model().bodies.size());
  const int hum = sys.model().findBody("humerus"), uln = sys.model().findBody("ulna");
  const Mat3 R_sh = rotationFromVector(r_sh);
  EXPECT_LT((p[hum] - Vec3(0, 1.40, 0.18)).norm(), 1e-14);
  EXPECT_LT((R[hum] - R_sh).norm(), 1e-14);
  const Vec3 p_elbow = Vec3(0, 1.40, 0.18) + R_sh * Vec3(0, -0.30, 0);
  EXPECT_LT((p[uln] - p_elbow).norm(), 1e-14);
  EXPECT_LT((R[uln] - R_sh * rotationFromVector(Vec3(0, 0, elbow))).norm(), 1e-14);
  const std::vector<std::string> labels = bodyPoseLabels(sys.model());
  ASSERT_EQ(labels.size(), 6 * sys.model().bodies.size());
  EXPECT_EQ(labels[6 * hum + 0], "humerus.px");
  EXPECT_EQ(labels[6 * hum + 5], "humerus.rz");
  Eigen::VectorXd row(labels.size());
  bodyPoseRow(R, p, row);
  EXPECT_LT((row.segment<3>(6 * hum + 3) - r_sh).norm(), 1e-14);
  EXPECT_LT((row.segment<3>(6 * uln) - p_elbow).norm(), 1e-14);
  Eigen::VectorXd short_row(3);
  EXPECT_THROW(bodyPoseRow(R, p, short_row), std::invalid_argument);
}

}  // namespace moment_arms_test
}  // namespace somato
