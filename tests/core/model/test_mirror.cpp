// Tests of core/src/model/mirror.cpp: the geometric kernels against S R S with S = diag(1,1,-1),
// exact involution (mirror twice = the input, bit for bit).
#include <somato/core/model/joint_limit.h>
#include <somato/core/model/mirror.h>
#include <somato/core/model/model_xml.h>

#include "random_model.h"
#include "test_support.h"

#include <algorithm>
#include <random>

namespace somato {
namespace mirror_test {

const Mat3 S = Vec3(1, 1, -1).asDiagonal();

TEST(Mirror, KernelsAreTheReflectionThroughTheSagittalPlane) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 50; ++k) {
    const Vec3 p(u(rng), u(rng), u(rng));
    EXPECT_EQ(mirrorPoint(p), S * p);
    EXPECT_EQ(mirrorPoint(mirrorPoint(p)), p);
    const Vec3 r = test::randomRotationVector(rng, 3.0);
    const Mat3 R = rotationFromVector(r);
    EXPECT_LT((rotationFromVector(mirrorRotationVector(r)) - S * R * S).norm(), 1e-14);
    EXPECT_EQ(mirrorRotationVector(mirrorRotationVector(r)), r);
    // A pin turns by the same angle about the mirrored axis.
    const Vec3 a = r.normalized();
    const double angle = u(rng) * 2;
    EXPECT_LT((rotationFromVector(mirrorPinAxis(a) * angle) - S * rotationFromVector(a * angle) * S)
                  .norm(),
              1e-14);
    // Inertia: S I S, symmetric and with the same principal moments.
    Mat3 A;
    for (int i = 0; i < 9; ++i) A(i / 3, i % 3) = u(rng);
    const Mat3 I = A * A.transpose() + Mat3::Identity();
    EXPECT_EQ(mirrorInertia(I), Mat3(S * I * S));
    EXPECT_EQ(mirrorInertia(mirrorInertia(I)), I);
  }
}

TEST(Mirror, RangesAndNames) {
  const CoordinateRange rx = mirrorRange({"rx", -0.2, 1.0});
  EXPECT_EQ(rx.min, -1.0);
  EXPECT_EQ(rx.max, 0.2);
  const CoordinateRange pz = mirrorRange({"pz", 0.1, 0.3});
  EXPECT_EQ(pz.min, -0.3);
  EXPECT_EQ(pz.max, -0.1);
  for (const char* c : {"rz", "px", "py", "angle"}) {
    const CoordinateRange r = mirrorRange({c, -0.5, 2.0});
    EXPECT_EQ(r.min, -0.5) << c;
    EXPECT_EQ(r.max, 2.0) << c;
  }
  const MirrorNames n;
  EXPECT_EQ(mirrorName("m_teres_minor_r", n), "m_teres_minor_l");
  EXPECT_EQ(mirrorName("m_teres_minor_l", n), "m_teres_minor_r");
  EXPECT_EQ(mirrorName("sacrum", n), "sacrum");
  EXPECT_EQ(mirrorName("_r", n), "_r");  // the bare suffix is not a side
  EXPECT_EQ(mirrorName("ground", n), "ground");
  EXPECT_EQ(mirrorMarkerName("RASI", n), "LASI");
  EXPECT_EQ(mirrorMarkerName("LFHD", n), "RFHD");
  EXPECT_EQ(mirrorMarkerName("C7", n), "C7");
  EXPECT_EQ(mirrorMarkerName("R", n), "R");
}

// Pose coordinates of the mirrored model: rx, ry, pz change sign.
TEST(Mirror, MirrorTwiceIsTheIdentity) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Model m = test::makeRandomModel(test::RandomModelSpec{}, seed);
    const Model mm = mirrorModel(mirrorModel(m));
    EXPECT_EQ(writeModel(mm), writeModel(m)) << seed;
    EXPECT_NE(writeModel(mirrorModel(m)), writeModel(m)) << seed;
  }
  const Model arm = loadModel(test::modelPath("elbow_ligaments.xml"));
  EXPECT_EQ(writeModel(mirrorModel(mirrorModel(arm))), writeModel(arm));
}

TEST(Mirror, ContactPointsSwapNameAndBody) {
  const ContactPoint p{"heel_r", "foot_r", Vec3(-0.033, -0.075, 0.005), {}};
  const ContactPoint m = mirrorContactPoint(p, MirrorNames{});
  EXPECT_EQ(m.name, "heel_l");
  EXPECT_EQ(m.body, "foot_l");
  EXPECT_EQ(m.position_m, Vec3(-0.033, -0.075, -0.005));
  const ContactPoint back = mirrorContactPoint(m, MirrorNames{});
  EXPECT_EQ(back.name, p.name);
  EXPECT_EQ(back.position_m, p.position_m);
}

void expectSameLimit(const JointLimit& a, const JointLimit& b) {
  EXPECT_EQ(a.joint, b.joint);
  EXPECT_EQ(a.sequence, b.sequence) << a.joint;
  EXPECT_EQ(a.source, b.source) << a.joint;
  ASSERT_EQ(a.ranges.size(), b.ranges.size()) << a.joint;
  for (size_t k = 0; k < a.ranges.size(); ++k) {
    EXPECT_EQ(a.ranges[k].angle, b.ranges[k].angle) << a.joint;
    EXPECT_EQ(a.ranges[k].name, b.ranges[k].name) << a.joint;
    EXPECT_EQ(a.ranges[k].min_rad, b.ranges[k].min_rad) << a.joint << " " << a.ranges[k].name;
    EXPECT_EQ(a.ranges[k].max_rad, b.ranges[k].max_rad) << a.joint << " " << a.ranges[k].name;
  }
  ASSERT_EQ(a.couplings.size(), b.couplings.size()) << a.joint;
  for (size_t k = 0; k < a.couplings.size(); ++k) {
    EXPECT_EQ(a.couplings[k].angle, b.couplings[k].angle) << a.joint;
    EXPECT_EQ(a.couplings[k].by, b.couplings[k].by) << a.joint;
    EXPECT_EQ(a.couplings[k].by_rad, b.couplings[k].by_rad) << a.joint;
    EXPECT_EQ(a.couplings[k].min_rad, b.couplings[k].min_rad) << a.joint;
    EXPECT_EQ(a.couplings[k].max_rad, b.couplings[k].max_rad) << a.joint;
  }
}

TEST(Mirror, JointLimitsAreMirrored) {
  const Model h = loadModel(test::modelPath("human53.xml"));
  ASSERT_EQ(h.joint_limits.size(), 4u);
  // Right side only, and a wrong left knee limit: mirrorSide drops it and makes the left
  // limits from the right ones, equal to the committed (generated) left limits field by field.
  Model r = h;
  r.joint_limits.erase(
      std::remove_if(r.joint_limits.begin(), r.joint_limits.end(),
                     [](const JointLimit& l) { return l.joint == "glenohumeral_l"; }),
      r.joint_limits.end());
  r.joint_limits[r.findJointLimit("knee_l")].ranges[0].max_rad = 1.0;
  const Model side = mirrorSide(r);
  ASSERT_EQ(side.joint_limits.size(), h.joint_limits.size());
  for (size_t k = 0; k < h.joint_limits.size(); ++k)
    expectSameLimit(side.joint_limits[k], h.joint_limits[k]);
  EXPECT_TRUE(validate(side).empty());
  // The left limit judges the mirror-image rotation S R S of the right knee exactly as the
  // right limit judges R (rotations about X and Y change sign, about Z keep it).
  const JointLimit& kr = side.joint_limits[side.findJointLimit("knee_r")];
  const JointLimit& kl = side.joint_limits[side.findJointLimit("knee_l")];
  std::mt19937 rng(11);
  int outside = 0;
  for (int k = 0; k < 200; ++k) {
    const Mat3 R = rotationFromVector(test::randomRotationVector(rng, 1.5));
    const Vec3 er = jointLimitExcess(kr, jointAngles(kr, R));
    const Vec3 el = jointLimitExcess(kl, jointAngles(kl, Mat3(S * R * S)));
    EXPECT_LT((er - el).cwiseAbs().maxCoeff(), 1e-12) << k;
    outside += er.maxCoeff() > 0;
  }
  EXPECT_GT(outside, 20);  // the poses test the limits, not just their insides
  // The whole model mirrored: knee_l's limit becomes knee_r's, and since human53 is
  // symmetric it equals the original right limit; mirroring twice is the identity.
  const Model w = mirrorModel(h);
  for (const JointLimit& l : h.joint_limits)
    expectSameLimit(w.joint_limits[w.findJointLimit(l.joint)], l);
  EXPECT_EQ(w.joint_limits[0].joint, "knee_l");  // in place: h's first limit is knee_r
  const Model ww = mirrorModel(w);
  for (size_t k = 0; k < h.joint_limits.size(); ++k)
    expectSameLimit(ww.joint_limits[k], h.joint_limits[k]);
  EXPECT_EQ(writeModel(ww), writeModel(h));
  // A limit with an invalid sequence has no mirror image: mirrorSide makes no copy,
  // mirrorModel only swaps the name; validate() reports it where it was read.
  Model bad = r;
  bad.joint_limits[bad.findJointLimit("glenohumeral_r")].sequence = "ZZY";
  const Model bs = mirrorSide(bad);
  EXPECT_LT(bs.findJointLimit("glenohumeral_l"), 0);
  EXPECT_GE(bs.findJointLimit("knee_l"), 0);
  EXPECT_FALSE(validate(bs).empty());
  const Model bw = mirrorModel(bad);
  const JointLimit& g = bw.joint_limits[bw.findJointLimit("glenohumeral_l")];
  EXPECT_EQ(g.sequence, "ZZY");
  EXPECT_EQ(g.ranges[0].min_rad,
            h.joint_limits[h.findJointLimit("glenohumeral_r")].ranges[0].min_rad);
}

}  // namespace mirror_test
}  // namespace somato
