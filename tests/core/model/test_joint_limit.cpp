// Tests of core/src/model/joint_limit.cpp: joint angles of every Cardan and Euler sequence against
// an independent decomposition (Eigen's eulerAngles), coupled ranges, excess, clamping, the
// mirror image, and the checks validate() reports.
#include <gtest/gtest.h>
#include <somato/core/model/joint_limit.h>
#include <somato/core/model/mirror.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace somato {
namespace joint_limit_test {

constexpr double kDeg = M_PI / 180;

const char* kSequences[] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX",
                            "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ"};

double wrap(double a) { return std::remainder(a, 2 * M_PI); }

TEST(JointAngles, EverySequenceAgreesWithEigensDecomposition) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const char* s : kSequences) {
    int a[3];
    ASSERT_TRUE(parseAngleSequence(s, a, nullptr)) << s;
    const bool euler = a[0] == a[2];
    double worst_R = 0, worst_q = 0;
    for (int t = 0; t < 500; ++t) {
      const Mat3 R = Eigen::Quaterniond::UnitRandom().toRotationMatrix() *
                     Eigen::AngleAxisd(0.1 * u(rng), Vec3::UnitX()).toRotationMatrix();
      const JointAngles q = anglesFromRotation(s, R);
      // The product of the three elementary rotations gives R back.
      const Mat3 back = Eigen::AngleAxisd(q[0], Vec3::Unit(a[0])).toRotationMatrix() *
                        Eigen::AngleAxisd(q[1], Vec3::Unit(a[1])).toRotationMatrix() *
                        Eigen::AngleAxisd(q[2], Vec3::Unit(a[2])).toRotationMatrix();
      worst_R = std::max(worst_R, (back - R).norm());
      EXPECT_LE((rotationFromAngles(s, q) - R).norm(), 1e-12);
      // Eigen's decomposition (q1 in [0, pi]) is ours or its twin (q1 + pi, -+q2, q3 + pi).
      const Vec3 e = R.eulerAngles(a[0], a[1], a[2]);
      const Vec3 twin(e[0] + M_PI, euler ? -e[1] : M_PI - e[1], e[2] + M_PI);
      double d1 = 0, d2 = 0;
      for (int k = 0; k < 3; ++k) {
        d1 = std::max(d1, std::abs(wrap(q[k] - e[k])));
        d2 = std::max(d2, std::abs(wrap(q[k] - twin[k])));
      }
      worst_q = std::max(worst_q, std::min(d1, d2));
      // Ranges: q2 in [-pi/2, pi/2] (Cardan) or [0, pi] (Euler).
      if (euler) {
        EXPECT_GE(q[1], 0);
        EXPECT_LE(q[1], M_PI);
      } else {
        EXPECT_LE(std::abs(q[1]), M_PI / 2);
      }
    }
    EXPECT_LE(worst_R, 1e-12) << s;
    EXPECT_LE(worst_q, 1e-9) << s;
    // The singular middle angle: still an exact decomposition, q3 = 0.
    const JointAngles qs(0.3, euler ? 0.0 : M_PI / 2, 0.2);
    const Mat3 Rs = rotationFromAngles(s, qs);
    const JointAngles q = anglesFromRotation(s, Rs);
    EXPECT_LE((rotationFromAngles(s, q) - Rs).norm(), 1e-12) << s;
    EXPECT_EQ(q[2], 0) << s;
  }
  // Round trip of angles inside the principal ranges.
  const JointAngles q(-1.2, 0.3, 0.4);
  EXPECT_LE((anglesFromRotation("ZXY", rotationFromAngles("ZXY", q)) - q).norm(), 1e-14);
}

TEST(JointAngles, SequenceErrors) {
  int a[3];
  std::string why;
  EXPECT_FALSE(parseAngleSequence("ZX", a, &why));
  EXPECT_NE(why.find("is not three axes"), std::string::npos);
  EXPECT_FALSE(parseAngleSequence("ZZX", a, &why));
  EXPECT_NE(why.find("consecutive axes must differ"), std::string::npos);
  EXPECT_FALSE(parseAngleSequence("ZQX", a, &why));
  EXPECT_NE(why.find("'Q' is not X, Y or Z"), std::string::npos);
  EXPECT_TRUE(parseAngleSequence("zxy", a, &why));
  EXPECT_EQ(a[0], 2);
  EXPECT_THROW(rotationFromAngles("ZZX", JointAngles::Zero()), std::invalid_argument);
}

// A knee in the shape of human53's: flexion negative, axial rotation coupled to it.
JointLimit knee() {
  JointLimit k;
  k.joint = "knee_r";
  k.sequence = "ZXY";
  k.ranges = {{0, "flexion", -140 * kDeg, 5 * kDeg},
              {1, "adduction", -3 * kDeg, 5 * kDeg},
              {2, "axial_rotation"}};
  k.couplings = {{2,
                  0,
                  {-90 * kDeg, -30 * kDeg, -5 * kDeg},
                  {-45 * kDeg, -45 * kDeg, -23 * kDeg},
                  {25 * kDeg, 25 * kDeg, 10 * kDeg}}};
  return k;
}

TEST(JointLimitRanges, CoupledRangeIsPiecewiseLinearAndConstantOutside) {
  const JointLimit k = knee();
  JointAngles lo, hi;
  bool limited[3];
  jointAngleRanges(k, JointAngles(-60 * kDeg, 0, 0), &lo, &hi, limited);
  EXPECT_TRUE(limited[0] && limited[1] && limited[2]);
  EXPECT_NEAR(lo[2], -45 * kDeg, 1e-15);
  EXPECT_NEAR(hi[2], 25 * kDeg, 1e-15);
  EXPECT_NEAR(lo[0], -140 * kDeg, 1e-15);
  jointAngleRanges(k, JointAngles(-17.5 * kDeg, 0, 0), &lo, &hi);  // half way -30 .. -5
  EXPECT_NEAR(lo[2], -34 * kDeg, 1e-14);
  EXPECT_NEAR(hi[2], 17.5 * kDeg, 1e-14);
  jointAngleRanges(k, JointAngles(2 * kDeg, 0, 0), &lo, &hi);  // beyond the last knot
  EXPECT_NEAR(lo[2], -23 * kDeg, 1e-15);
  EXPECT_NEAR(hi[2], 10 * kDeg, 1e-15);
  jointAngleRanges(k, JointAngles(-130 * kDeg, 0, 0), &lo, &hi);  // before the first
  EXPECT_NEAR(lo[2], -45 * kDeg, 1e-15);
  // An angle with a name only is not limited.
  JointLimit n = k;
  n.couplings.clear();
  jointAngleRanges(n, JointAngles::Zero(), &lo, &hi, limited);
  EXPECT_FALSE(limited[2]);
  EXPECT_TRUE(std::isinf(hi[2]));
}

TEST(JointLimitRanges, ExcessAndClampDriverFirst) {
  const JointLimit k = knee();
  // Extended knee (flexion -2 deg) with 30 deg external rotation: 7 deg outside (-23).
  JointAngles q(-2 * kDeg, 1 * kDeg, -30 * kDeg);
  Vec3 e = jointLimitExcess(k, q);
  EXPECT_NEAR(e[2], 7 * kDeg, 1e-14);
  EXPECT_EQ(e[0], 0);
  EXPECT_EQ(e[1], 0);
  // The same rotation at 60 deg of flexion is inside.
  EXPECT_EQ(jointLimitExcess(k, JointAngles(-60 * kDeg, 0, -30 * kDeg)).norm(), 0);
  // Clamp: flexion first (150 -> 140), then rotation against the range at 140 deg.
  q = JointAngles(-150 * kDeg, 8 * kDeg, 40 * kDeg);
  const JointAngles c = clampJointAngles(k, q);
  EXPECT_NEAR(c[0], -140 * kDeg, 1e-15);
  EXPECT_NEAR(c[1], 5 * kDeg, 1e-15);
  EXPECT_NEAR(c[2], 25 * kDeg, 1e-15);
  EXPECT_EQ(jointLimitExcess(k, c).norm(), 0);
  // Hyperextension 10 deg: flexion clamped to +5, rotation to that range.
  const JointAngles h = clampJointAngles(k, JointAngles(10 * kDeg, 0, -30 * kDeg));
  EXPECT_NEAR(h[0], 5 * kDeg, 1e-15);
  EXPECT_NEAR(h[2], -23 * kDeg, 1e-15);
  // Inside: unchanged.
  const JointAngles in(-40 * kDeg, 0, 5 * kDeg);
  EXPECT_EQ(clampJointAngles(k, in), in);
  EXPECT_EQ(jointAngleName(k, 2), "axial_rotation");
  JointLimit unnamed;
  EXPECT_EQ(jointAngleName(unnamed, 1), "q2");
}

TEST(JointLimitMirror, TheMirroredLimitJudgesTheMirroredRotationAlike) {
  const JointLimit r = knee();
  const JointLimit l = mirrorJointLimit(r, "knee_l");
  EXPECT_EQ(l.joint, "knee_l");
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  int outside = 0;
  for (int t = 0; t < 400; ++t) {
    const JointAngles q(-70 * kDeg + 80 * kDeg * u(rng), 8 * kDeg * u(rng), 50 * kDeg * u(rng));
    const Mat3 R = rotationFromAngles(r.sequence, q);
    // Mirror of a rotation: reflect through Z (rotation vectors (rx, ry, rz) -> (-rx, -ry, rz)).
    const Mat3 Rm = rotationFromVector(mirrorRotationVector(vectorFromRotation(R)));
    const Vec3 er = jointLimitExcess(r, jointAngles(r, R));
    const Vec3 el = jointLimitExcess(l, jointAngles(l, Rm));
    EXPECT_LE((er - el).norm(), 1e-12) << t;
    outside += er.norm() > 0;
    // Clamping commutes with mirroring.
    const Mat3 cr = rotationFromAngles(r.sequence, clampJointAngles(r, jointAngles(r, R)));
    const Mat3 cl = rotationFromAngles(l.sequence, clampJointAngles(l, jointAngles(l, Rm)));
    EXPECT_LE((rotationFromVector(mirrorRotationVector(vectorFromRotation(cr))) - cl).norm(),
              1e-12);
  }
  EXPECT_GT(outside, 50);  // the sample exercises the limits
  EXPECT_LT(outside, 390);
}

TEST(JointLimitCheck, ReportsEveryProblem) {
  Model m;
  m.name = "m";
  m.bodies.resize(2);
  m.bodies[0].name = "a";
  m.bodies[1].name = "b";
  m.joints.resize(2);
  m.joints[0] = Joint{};
  m.joints[0].name = "ja";
  m.joints[0].type = JointType::Ball;
  m.joints[1] = Joint{};
  m.joints[1].name = "jp";
  m.joints[1].type = JointType::Pin;
  JointLimit k = knee();
  k.joint = "ja";
  EXPECT_TRUE(checkJointLimit(k, m).empty());
  k.joint = "jp";
  k.sequence = "ZXZX";
  k.ranges.push_back({0, "", 1, 0});
  k.couplings.push_back({1, 1, {0, 0}, {0, 1}, {1, 0}});
  const std::vector<std::string> p = checkJointLimit(k, m);
  auto has = [&](const std::string& text) {
    for (const std::string& s : p)
      if (s.find(text) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(has("joint 'jp' is a pin joint"));
  EXPECT_TRUE(has("is not three axes"));
  EXPECT_TRUE(has("angle 1 has more than one range"));
  EXPECT_TRUE(has("angle 1: min 57.2958 deg is above max 0 deg"));
  EXPECT_TRUE(has("coupled range of angle 2 depends on itself"));
  EXPECT_TRUE(has("coupled range of angle 2, point 2: min 57.2958 deg is above max 0 deg"));
  EXPECT_TRUE(has("point 2: 'by' 0 deg is not above the previous 0 deg"));
  k.joint = "nope";
  EXPECT_EQ(checkJointLimit(k, m)[0], "joint 'nope' is not in the model");
}

}  // namespace joint_limit_test
}  // namespace somato
