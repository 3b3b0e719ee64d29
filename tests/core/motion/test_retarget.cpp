// Tests for BVH retargeting (core/src/motion/retarget.cpp) and `somato motion retarget`.
#include <somato/core/motion/retarget.h>

#include <somato/core/io/table.h>
#include <somato/core/model/joint_limit.h>
#include <somato/core/model/model_xml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>

#include "retarget_fixtures.h"
#include "test_support.h"

namespace somato {
namespace retarget_test {

using test::expectInputError;
constexpr double kDeg = M_PI / 180.0;
using test::human53;
using test::kTrials;
using test::mapPath;
using test::topo53;

double coord(const Eigen::VectorXd& q, const std::string& name) {
  const int i = topo53().findCoordinate(name);
  EXPECT_GE(i, 0) << name;
  return i >= 0 ? q[i] : NAN;
}

// A small BVH in CMU's axes (Y up, Z forward, X left), centimetres. Frame 0: T-pose rest.
// Frame 1: arm down (Zrotation 90 about the forward axis), spine flexed 12 deg (Xrotation
// about the left axis), chest extended 6 deg, root moved to (10, 91, 20). Frame 2: arm down,
// forearm flexed 90 deg (local Y = the model's Z after the arm turned) and twisted 20 deg
// about its long axis (local X).
const char* kSmall = R"(HIERARCHY
ROOT hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT chest
    {
      OFFSET 0 20 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT rarm
      {
        OFFSET -17 20 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT rforearm
        {
          OFFSET -28 0 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {
            OFFSET -27 0 5
          }
        }
      }
    }
  }
  JOINT rthigh
  {
    OFFSET -8.5 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -41.5 0
    }
  }
  JOINT lthigh
  {
    OFFSET 8.5 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
  }
}
MOTION
Frames: 3
Frame Time: 0.01
0 91 0 0 0 0  0 0 0  0 0 0   0 0 0  0 0 0  0 0 0  0 0 0
10 91 20 0 0 0  0 12 0  0 -6 0   90 0 0  0 0 0  0 0 0  0 0 0
0 91 0 0 0 0  0 0 0  0 0 0   90 0 0  0 20 90  0 0 0  0 0 0
)";

const char* kSmallMap = R"(# test map
axes +Z +Y -X
unit 0.01
root hips pelvis origin=rthigh,lthigh
body pelvis hips
body L1 spine
body T1 chest spread=range
body humerus_r rarm rest=x:-90
body ulna_r rforearm rest=x:-90 keep=z
body femur_r rthigh
)";

TEST(Retarget, SyntheticMotionMapsExactly) {
  const BvhFile bvh = parseBvh(kSmall, "small.bvh");
  const RetargetMap map = parseRetargetMap(kSmallMap, "small.map.tsv");
  const Retargeter rt(map, bvh, human53(), topo53());
  const double tol = 1e-12;

  // Frame 0, rest: the T-pose arm's 90 deg abduction (-x on the right) is spread evenly over
  // the chain sternoclavicular, acromioclavicular, glenohumeral (the chest's free joint gets 0).
  const Eigen::VectorXd q0 = rt.frame(0);
  for (const char* j : {"sternoclavicular_r", "acromioclavicular_r", "glenohumeral_r"})
    EXPECT_NEAR(coord(q0, std::string(j) + ".rx"), -30 * kDeg, tol) << j;
  EXPECT_NEAR(coord(q0, "thorax.rx"), 0, tol);
  EXPECT_NEAR(coord(q0, "pelvis.py"), 0, tol);  // hip centres at 0.91 m = the model's

  // Frame 1: 12 deg spine flexion (model -z) over the 6 joints pelvis..L1 (sacroiliac,
  // L5_S1 ... L1_L2) evenly.
  const Eigen::VectorXd q1 = rt.frame(1);
  for (const char* j : {"sacroiliac", "L5_S1", "L4_L5", "L3_L4", "L2_L3", "L1_L2"}) {
    EXPECT_NEAR(coord(q1, std::string(j) + ".rz"), -2 * kDeg, tol) << j;
    EXPECT_NEAR(coord(q1, std::string(j) + ".rx"), 0, tol) << j;
  }
  // Chest extended 6 deg relative to the spine segment: over T12_L1 ... T1_T2 in proportion
  // to each joint's extension limit (rz max: 4 deg at T12_L1, 3 at T11_T12 and T10_T11, 3 at
  // T9..T1: total 37 deg).
  EXPECT_NEAR(coord(q1, "T12_L1.rz"), 6 * kDeg * 4 / 37, 1e-12);
  EXPECT_NEAR(coord(q1, "T5_T6.rz"), 6 * kDeg * 3 / 37, 1e-12);
  // Root: the hip centres' midpoint (10, 91, 20) cm -> model (0.20, 0.91, -0.10) m; the
  // joint's parent frame is at (0, 0.91, 0).
  EXPECT_NEAR(coord(q1, "pelvis.px"), 0.20, tol);
  EXPECT_NEAR(coord(q1, "pelvis.py"), 0.0, tol);
  EXPECT_NEAR(coord(q1, "pelvis.pz"), -0.10, tol);

  // Global orientations: T1 and humerus equal their targets (the chain's last joint takes
  // the exact remainder). T1 = chest global = (12 deg flexion)(6 deg extension) = 6 deg flexion;
  // the arm hangs from the chest (local Zrotation 90 undoes the T-pose), so it is flexed 6 deg too.
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  linkPoses(topo53(), q1, R, p);
  const Eigen::Matrix3d expect_T1 =
      Eigen::AngleAxisd(-6 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((R[topo53().findLink("T1")] - expect_T1).norm(), 1e-12);
  EXPECT_LT((R[topo53().findLink("humerus_r")] - expect_T1).norm(), 1e-12);

  // Frame 2: no spine rotation, arm down: the arm chain is neutral.
  const Eigen::VectorXd q2 = rt.frame(2);
  for (const char* j : {"sternoclavicular_r", "acromioclavicular_r", "glenohumeral_r"})
    EXPECT_LT(q2.segment<3>(topo53().findCoordinate(std::string(j) + ".rx")).norm(), tol) << j;
  // keep=z keeps the 90 deg elbow flexion and drops the 20 deg twist.
  EXPECT_NEAR(coord(q2, "elbow_r.rz"), 90 * kDeg, tol);
  EXPECT_NEAR(coord(q2, "elbow_r.rx"), 0, tol);
  EXPECT_NEAR(coord(q2, "elbow_r.ry"), 0, tol);
  // Without keep= the same frame keeps the twist (about the forearm's long axis, model y).
  std::string m2 = kSmallMap;
  m2.replace(m2.find(" keep=z"), 7, "");
  const Retargeter all(parseRetargetMap(m2, "m2.tsv"), bvh, human53(), topo53());
  const Eigen::VectorXd q2b = all.frame(2);
  const Eigen::Matrix3d want =
      Eigen::AngleAxisd(20 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() *
      Eigen::AngleAxisd(90 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT(
      (rotationFromVector(q2b.segment<3>(topo53().findCoordinate("elbow_r.rx"))) - want).norm(),
      1e-12);
}

TEST(Retarget, AlignLaysModelBonesOnBvhBones) {
  // The forearm's End Site points 10.5 deg forward of lateral; align= makes the model's
  // forearm (ulna origin -> hand origin) point there in the rest frame.
  std::string m = kSmallMap;
  m.replace(m.find("keep=z"), 6, "align=hand_r:rforearm/end");
  const BvhFile bvh = parseBvh(kSmall, "small.bvh");
  const Retargeter rt(parseRetargetMap(m, "align.tsv"), bvh, human53(), topo53());
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  linkPoses(topo53(), rt.frame(0), R, p);
  const Eigen::Vector3d bone = p[topo53().findLink("hand_r")] - p[topo53().findLink("ulna_r")];
  const Eigen::Vector3d want = Eigen::Vector3d(5, 0, 27).normalized();  // C * (-27, 0, 5)
  EXPECT_LT((bone.normalized() - want).norm(), 1e-12);
}

TEST(Retarget, ReportsAndClampsRangeViolations) {
  // Rest frame: 30 deg abduction per joint; acromioclavicular_r.rx range is +-10 deg,
  // sternoclavicular_r.rx -25..8, glenohumeral_r.rx -80..10.
  const BvhFile bvh = parseBvh(kSmall, "small.bvh");
  const Retargeter rt(parseRetargetMap(kSmallMap, "small.map.tsv"), bvh, human53(), topo53());
  RetargetOptions o;
  o.start_s = 0;
  o.end_s = 0;
  const RetargetResult r = rt.run(o);
  ASSERT_EQ(r.q.rows(), 1);
  double ac = -1, sc = -1;
  for (const RangeViolation& v : r.violations) {
    if (v.coordinate == "acromioclavicular_r.rx") ac = v.excess();
    if (v.coordinate == "sternoclavicular_r.rx") sc = v.excess();
    EXPECT_NE(v.coordinate, "glenohumeral_r.rx");
  }
  EXPECT_NEAR(ac, 20 * kDeg, 1e-9);
  EXPECT_NEAR(sc, 5 * kDeg, 1e-9);
  o.clamp = true;
  const RetargetResult c = rt.run(o);
  EXPECT_EQ(c.violations.size(), r.violations.size());  // reported before clamping
  const int i = topo53().findCoordinate("acromioclavicular_r.rx");
  EXPECT_NEAR(c.q(0, i), -10 * kDeg, 1e-12);
  // The arm still reaches its target: glenohumeral takes the remainder (-30 - 5 - 20).
  EXPECT_NEAR(c.q(0, topo53().findCoordinate("glenohumeral_r.rx")), -55 * kDeg, 1e-9);
}

TEST(Retarget, MapErrorsNameFileAndLine) {
  const std::string text =
      "axes +Z +Y +X\n"                 // 1: left-handed
      "unit -1\n"                       // 2
      "root hips pelvis scale=abc\n"    // 3
      "body pelvis hips rest=q:10\n"    // 4
      "bogus line\n"                    // 5
      "body L1 spine spread=L1_L2:x\n"  // 6
      "body L1 spine keep=w\n";         // 7
  expectInputError(
      [&] { parseRetargetMap(text, "bad.map.tsv"); },
      {"bad.map.tsv:1: axes: the axes form a left-handed frame", "bad.map.tsv:2: unit",
       "bad.map.tsv:3: root: scale='abc'", "bad.map.tsv:4: body 'pelvis': rest: rotation 'q:10'",
       "bad.map.tsv:5: unknown directive 'bogus'", "bad.map.tsv:6: body 'L1': spread",
       "bad.map.tsv:7: body 'L1' is mapped twice (first on line 6)",
       "bad.map.tsv:7: body 'L1': keep='w'"});
  // Names checked against the BVH and the model.
  const BvhFile bvh = parseBvh(kSmall, "small.bvh");
  const std::string names =
      "axes +Z +Y -X\nunit 0.01\nroot hips pelvis\nbody pelvis hips\n"
      "body femur_r rthigh spread=hip_r:0.5\n"        // 5: weights sum to 0.5
      "body humerus_r rArm\n"                         // 6: unknown BVH joint
      "body humerous_r rarm\n"                        // 7: unknown body
      "body vl_quadriceps_r rthigh\n"                 // 8: virtual link
      "body tibia_r rthigh keep=z spread=L1_L2:1\n";  // 9: L1_L2 not in the chain
  expectInputError(
      [&] { Retargeter(parseRetargetMap(names, "names.tsv"), bvh, human53(), topo53()); },
      {"names.tsv:6: BVH joint 'rArm' is not in small.bvh",
       "names.tsv:7: body 'humerous_r' is not a body",
       "names.tsv:8: body 'vl_quadriceps_r' is not a body of the model (it is a virtual link"});
  const std::string chain =
      "axes +Z +Y -X\nunit 0.01\nroot hips pelvis\nbody pelvis hips\n"
      "body femur_r rthigh spread=hip_r:0.5\n"
      "body tibia_r rthigh spread=L1_L2:1\n";
  expectInputError(
      [&] { Retargeter(parseRetargetMap(chain, "chain.tsv"), bvh, human53(), topo53()); },
      {"chain.tsv:5: body 'femur_r': spread weights sum to 0.5",
       "chain.tsv:6: body 'tibia_r': spread: joint 'L1_L2' is not in its chain (knee_r)"});
  expectInputError([&] { readRetargetMap("/nonexistent/x.map.tsv"); },
                   {"/nonexistent/x.map.tsv", "cannot read the retargeting map: the file does not exist"});
  expectInputError([&] { parseRetargetMap("unit 1\n", "empty.tsv"); },
                   {"empty.tsv: no 'axes' line"});
}

// A leg in CMU's axes: thigh, shin, foot (toes forward, +Z). Frame 0: rest. Frame 1: the
// right foot turned 40 deg about the vertical against the straight shin (ankle, knee and hip
// rotation can share it). Frame 2: knee flexed 30 deg, foot turned 22 deg against the shin (a
// flexed knee passes little to the hip: turning the thigh about its axis no longer turns the
// shank about its own, so ankle and knee take it). Frame 3: the foot turned 120 deg (beyond what
// ankle, knee and hip can take together). Frame 4: foot turned 10 deg (inside the ankle's range).
const char* kLeg = R"(HIERARCHY
ROOT hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT rthigh
  {
    OFFSET -8.5 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT rshin
    {
      OFFSET 0 -41.5 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT rfoot
      {
        OFFSET 0 -42 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -5 15
        }
      }
    }
  }
  JOINT lthigh
  {
    OFFSET 8.5 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
  }
}
MOTION
Frames: 5
Frame Time: 0.01
0 91 0 0 0 0  0 0 0  0 0 0  0 0 0    0 0 0
0 91 0 0 0 0  0 0 0  0 0 0  0 0 -40  0 0 0
0 91 0 0 0 0  0 0 0  0 30 0  0 0 -22  0 0 0
0 91 0 0 0 0  0 0 0  0 0 0  0 0 -120  0 0 0
0 91 0 0 0 0  0 0 0  0 0 0  0 0 -10  0 0 0
)";

const char* kLegMap = R"(axes +Z +Y -X
unit 0.01
root hips pelvis origin=rthigh,lthigh
body pelvis hips
body femur_r rthigh
body tibia_r rshin
body foot_r rfoot
)";

TEST(Retarget, LimbRedistributesTwistWithinRanges) {
  const BvhFile bvh = parseBvh(kLeg, "leg.bvh");
  const Retargeter plain(parseRetargetMap(kLegMap, "leg.map.tsv"), bvh, human53(), topo53());
  const Retargeter limb(
      parseRetargetMap(std::string(kLegMap) + "limb hip_r knee_r ankle_r\n", "leg.map.tsv"), bvh,
      human53(), topo53());
  ASSERT_EQ(limb.limbs().size(), 1u);
  const char* joints[] = {"hip_r", "knee_r", "ankle_r"};
  // Largest excess over the leg's limits (rad): the knee's anatomical limit (joint angles,
  // axial rotation coupled to flexion), the box ranges of hip and ankle.
  auto outside = [&](const Eigen::VectorXd& q) {
    double worst = 0;
    for (const char* jn : joints) {
      const Link& L = topo53().links[topo53().findLink(std::string(jn) == "hip_r"    ? "femur_r"
                                                       : std::string(jn) == "knee_r" ? "tibia_r"
                                                                                     : "foot_r")];
      const int li = human53().findJointLimit(jn);
      if (li >= 0) {
        const JointLimit& jl = human53().joint_limits[li];
        const Vec3 r = q.segment<3>(L.coord_offset);
        worst = std::max(worst,
                         jointLimitExcess(jl, jointAngles(jl, rotationFromVector(r))).maxCoeff());
        continue;
      }
      for (const CoordinateRange& r : human53().joints[L.joint].ranges) {
        const double v = coord(q, std::string(jn) + "." + r.coordinate);
        worst = std::max(worst, std::max(r.min - v, v - r.max));
      }
    }
    return worst;
  };
  const int foot = topo53().findLink("foot_r"), tibia = topo53().findLink("tibia_r"),
            femur = topo53().findLink("femur_r"), pelvis = topo53().findLink("pelvis");
  for (int f : {1, 2, 3, 4}) {
    const Eigen::VectorXd qp = plain.frame(f), ql = limb.frame(f);
    std::vector<Eigen::Matrix3d> Rp, Rl;
    std::vector<Eigen::Vector3d> pp, pl;
    linkPoses(topo53(), qp, Rp, pp);
    linkPoses(topo53(), ql, Rl, pl);
    // Always: the foot's and pelvis's orientations and every joint centre are unchanged; the
    // thigh and shank only turn about their long axes (model Y at neutral: hip to knee to ankle).
    EXPECT_LT((Rl[foot] - Rp[foot]).norm(), 1e-9) << "frame " << f;
    EXPECT_LT((Rl[pelvis] - Rp[pelvis]).norm(), 1e-12) << "frame " << f;
    for (int l : {femur, tibia, foot}) EXPECT_LT((pl[l] - pp[l]).norm(), 1e-9) << "frame " << f;
    for (int l : {femur, tibia}) {
      const Eigen::Matrix3d D = Rp[l].transpose() * Rl[l];  // in the body frame
      EXPECT_NEAR(std::abs(twistAngle(D, Eigen::Vector3d::UnitY())), Eigen::AngleAxisd(D).angle(),
                  1e-9);
    }
    if (f == 4) {  // inside the ranges already: nothing changes
      EXPECT_LT((ql - qp).norm(), 1e-15);
      EXPECT_EQ(outside(qp), 0);
      EXPECT_EQ(limb.frame(f, true), ql);  // and clamping changes nothing
      continue;
    }
    EXPECT_GT(outside(qp), 5 * kDeg) << "frame " << f;  // the ankle alone cannot take it
    // The knee's axial rotation (Grood & Suntay's q3; external is negative on the right).
    const JointLimit& kl = human53().joint_limits[human53().findJointLimit("knee_r")];
    const double knee_rot =
        jointAngles(kl, rotationFromVector(ql.segment<3>(topo53().links[tibia].coord_offset)))[2];
    if (f == 3) {
      // 120 deg: more than ankle (15), knee (23 external when straight) and hip (45) allow;
      // still better than before.
      EXPECT_GT(outside(ql), 0);
      EXPECT_LT(outside(ql), outside(qp));
      // With clamping everything ends inside (the foot then does not reach its target).
      EXPECT_LT(outside(limb.frame(f, true)), 1e-12);
    } else {
      EXPECT_EQ(outside(ql), 0) << "frame " << f << ": " << outside(ql) / kDeg << " deg";
      // The limb brings the ankle inside, so clamping (after the limb) changes nothing,
      // although the chain solve alone leaves the ankle outside (qp above).
      EXPECT_EQ(limb.frame(f, true), ql) << "frame " << f;
      // The turn is shared: the ankle takes its range less the margin, the rest goes up.
      EXPECT_LE(std::abs(coord(ql, "ankle_r.ry")), 14.75 * kDeg + 1e-9);
      EXPECT_GT(std::abs(coord(ql, "ankle_r.ry")), 10 * kDeg);
      if (f == 1) {
        // Straight knee: its anatomical limit allows 23 deg external rotation (measured at 5
        // deg of flexion), more than the box's 10; the hip takes the last few degrees.
        EXPECT_LT(knee_rot, -15 * kDeg);
        EXPECT_GE(knee_rot, -23 * kDeg);
        EXPECT_NEAR(knee_rot + coord(ql, "hip_r.ry"), -(40 - 14.75) * kDeg, 0.5 * kDeg);
      }
      if (f == 2) {
        // Knee flexed 30 deg (45 deg external allowed): it takes the 7.25 deg the ankle cannot.
        EXPECT_NEAR(knee_rot, -(22 - 14.75) * kDeg, 0.1 * kDeg);
      }
    }
  }
  // The whole run: no violations on frames 1, 2 and 4.
  const RetargetResult r = limb.run();
  for (const RangeViolation& v : r.violations) EXPECT_EQ(v.frame, 3) << v.coordinate;
  // Map errors.
  const std::string bad = std::string(kLegMap) + "limb hip_r ankle_r\nlimb hip_r knee_r mtp_r\n";
  expectInputError(
      [&] { Retargeter(parseRetargetMap(bad, "bad.tsv"), bvh, human53(), topo53()); },
      {"bad.tsv:8: limb: joint 'ankle_r' does not move a child of the body moved by 'hip_r'",
       "bad.tsv:9: limb: joint 'mtp_r' is pin, not a ball joint"});
  const std::string short_limb = std::string(kLegMap) + "limb hip_r\nlimb\n";
  expectInputError(
      [&] { parseRetargetMap(short_limb, "short.tsv"); },
      {"short.tsv:8: limb: expected two or more model joints", "short.tsv:9: limb: expected two"});
}

// --- the shipped maps on the shared kick files ---------------------------------------------

TEST(RetargetKick, CmuKicksJointRanges) {
  // Issue #6: the CMU kicks retarget without joint-range violations. With human53's
  // anatomical limits (docs/human53.md, "Anatomical joint limits": knee axial rotation coupled
  // to flexion, glenohumeral angles), checked in joint angles in place of those joints' box
  // ranges, the box ranges of every other joint, and the map's `limb` lines moving the feet's
  // turn-out into knee and hip rotation, no joint is outside in any frame. Before the limits
  // (box ranges only) the kicking foot's turn-out left ankle_r.ry 24.0 deg (10_01) and 19.8
  // deg (10_03) outside, because the flexed knee's box could not pass it on, and the left arm
  // swung across after the kick left glenohumeral_l.ry 7.0 deg outside.
  SOMATO_REQUIRE_SHARED_DATA(data);
  ASSERT_GE(human53().findJointLimit("knee_r"), 0);
  ASSERT_GE(human53().findJointLimit("knee_l"), 0);
  for (int t = 0; t < 2; ++t) {
    const BvhFile bvh = readBvh(data + "/" + kTrials[t].bvh);
    const Retargeter rt(readRetargetMap(mapPath(kTrials[t].map)), bvh, human53(), topo53());
    ASSERT_EQ(rt.limbs().size(), 2u);
    const RetargetResult r = rt.run();
    EXPECT_EQ(r.q.rows(), bvh.frames() - 1);  // frame 0 is the rest pose (first_frame 1)
    std::map<std::string, double> worst;
    for (const RangeViolation& v : r.violations)
      worst[v.coordinate] = std::max(worst[v.coordinate], v.excess());
    for (const auto& [name, excess] : worst)
      ADD_FAILURE() << kTrials[t].bvh << ": " << name << " up to " << excess / kDeg
                    << " deg outside";
    EXPECT_TRUE(r.violations.empty());
    // The kicking knee is really used beyond its old box: at the kick (the BVH toe's peak)
    // its axial rotation in joint angles exceeds the box's 10 deg of ry.
    const JointLimit& kl = human53().joint_limits[human53().findJointLimit("knee_r")];
    const int knee = topo53().findLink("tibia_r");
    double knee_rot = 0;
    for (int row = 0; row < r.q.rows(); ++row)
      if (std::abs(r.time_s[row] - kTrials[t].bvh_peak_s) < 0.05) {
        const Vec3 rv = r.q.row(row).segment<3>(topo53().links[knee].coord_offset).transpose();
        knee_rot = std::max(knee_rot, std::abs(jointAngles(kl, rotationFromVector(rv))[2]));
      }
    std::cout << kTrials[t].bvh << ": knee_r axial rotation up to " << knee_rot / kDeg
              << " deg near the kick\n";
    EXPECT_GT(knee_rot, 10 * kDeg) << kTrials[t].bvh;
    // The left arm's cross-body swing after the kick (10_01, 5.4-5.6 s) needs more rotation
    // about the vertical than the girdle's ranges: with spread=range and the glenohumeral
    // joint's anatomical limit, sternoclavicular_l stops exactly at its 15 deg and the
    // glenohumeral joint takes the rest (inside its limit, above).
    if (t == 0) {
      const int sc = topo53().findCoordinate("sternoclavicular_l.ry");
      EXPECT_NEAR(r.q.col(sc).cwiseAbs().maxCoeff(), 15 * kDeg, 1e-9);
    }
    // With clamping: every box range and every anatomical limit holds (limited joints are
    // clamped in joint angles, so their box ranges do not apply).
    RetargetOptions clamp;
    clamp.clamp = true;
    const RetargetResult c = rt.run(clamp);
    for (const Link& L : topo53().links) {
      if (L.joint < 0) continue;
      const int li = human53().findJointLimit(L.joint_name);
      if (li >= 0) {
        const JointLimit& jl = human53().joint_limits[li];
        for (int row = 0; row < c.q.rows(); ++row) {
          const Vec3 rv = c.q.row(row).segment<3>(L.coord_offset).transpose();
          EXPECT_LT(jointLimitExcess(jl, jointAngles(jl, rotationFromVector(rv))).maxCoeff(), 1e-9)
              << L.joint_name;
        }
        continue;
      }
      for (const CoordinateRange& range : human53().joints[L.joint].ranges) {
        const int i = topo53().findCoordinate(L.joint_name + "." + range.coordinate);
        EXPECT_GE(c.q.col(i).minCoeff(), range.min - 1e-12) << L.joint_name;
        EXPECT_LE(c.q.col(i).maxCoeff(), range.max + 1e-12) << L.joint_name;
      }
    }
  }
}

TEST(RetargetKick, ClampLeavesAnInsideMotionUnchanged) {
  // The CMU kicks end inside every range (CmuKicksJointRanges), although the chain solve
  // alone leaves the kicking ankle outside before the `limb` redistribution: clamping, which
  // for limb joints comes after the redistribution, must then change nothing, bit for bit.
  SOMATO_REQUIRE_SHARED_DATA(data);
  for (int t = 0; t < 2; ++t) {
    const BvhFile bvh = readBvh(data + "/" + kTrials[t].bvh);
    const RetargetMap map = readRetargetMap(mapPath(kTrials[t].map));
    const Retargeter rt(map, bvh, human53(), topo53());
    const RetargetResult r = rt.run();
    ASSERT_TRUE(r.violations.empty()) << kTrials[t].bvh;
    RetargetOptions clamp;
    clamp.clamp = true;
    const RetargetResult c = rt.run(clamp);
    ASSERT_EQ(c.q.rows(), r.q.rows());
    EXPECT_EQ((c.q - r.q).cwiseAbs().maxCoeff(), 0.0) << kTrials[t].bvh;
    // Without the limbs the ankle is outside, and there clamping does change the motion.
    RetargetMap no_limbs = map;
    no_limbs.limbs.clear();
    const Retargeter plain(no_limbs, bvh, human53(), topo53());
    const RetargetResult p = plain.run(), pc = plain.run(clamp);
    EXPECT_FALSE(p.violations.empty()) << kTrials[t].bvh;
    EXPECT_GT((pc.q - p.q).cwiseAbs().maxCoeff(), 1 * kDeg) << kTrials[t].bvh;
  }
}

TEST(RetargetKick, LimbsPointWhereTheBvhBonesPoint) {
  // With align=, the model's thigh, shank, upper arm and foot bones lie along the BVH's bones
  // in every frame (no keep= or clamping on those bodies), and in the rest frame the ankles
  // and wrists are where the scaled BVH puts them, up to the difference in proportions.
  SOMATO_REQUIRE_SHARED_DATA(data);
  const BvhFile bvh = readBvh(data + "/mocap_kick/cmu_bvh/cmu_10_01.bvh");
  const RetargetMap map = readRetargetMap(mapPath("cmu.map.tsv"));
  const Retargeter rt(map, bvh, human53(), topo53());
  struct Bone {
    const char* body;
    const char* child;
    const char* bvh;
    const char* bvh_child;
  };
  const Bone bones[] = {
      {"femur_r", "tibia_r", "rThigh", "rShin"},     {"tibia_r", "foot_r", "rShin", "rFoot"},
      {"femur_l", "tibia_l", "lThigh", "lShin"},     {"tibia_l", "foot_l", "lShin", "lFoot"},
      {"humerus_r", "ulna_r", "rShldr", "rForeArm"}, {"humerus_l", "ulna_l", "lShldr", "lForeArm"}};
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  BvhPose pose;
  double worst = 0;
  for (int f = 0; f < bvh.frames(); f += 7) {
    linkPoses(topo53(), rt.frame(f), R, p);
    bvhPose(bvh, f, pose);
    for (const Bone& b : bones) {
      const Eigen::Vector3d dm = p[topo53().findLink(b.child)] - p[topo53().findLink(b.body)];
      const Eigen::Vector3d db =
          map.C * (pose.p_GJ[bvh.findJoint(b.bvh_child)] - pose.p_GJ[bvh.findJoint(b.bvh)]);
      worst = std::max(worst, std::acos(std::min(1.0, dm.normalized().dot(db.normalized()))));
    }
  }
  EXPECT_LT(worst, 1e-6) << "largest angle between a model bone and its BVH bone: " << worst / kDeg
                         << " deg";

  // Rest frame (T-pose): ankle centres relative to the pelvis origin (the legs are scaled to
  // the model's), wrist centres relative to the shoulder centres (the arms are not: the
  // model's upper arm + forearm is 0.551 m, CMU's 0.508 m * scale).
  linkPoses(topo53(), rt.frame(0), R, p);
  bvhPose(bvh, 0, pose);
  const Eigen::Vector3d o =
      0.5 * (pose.p_GJ[bvh.findJoint("rThigh")] + pose.p_GJ[bvh.findJoint("lThigh")]);
  const double s = map.unit_m * map.root_scale;
  struct End {
    const char* body;
    const char* from_body;
    const char* bvh;
    const char* from_bvh;
    double tol_m;
  };
  for (const End& e :
       {End{"foot_r", "pelvis", "rFoot", "", 0.02}, End{"foot_l", "pelvis", "lFoot", "", 0.02},
        End{"hand_r", "humerus_r", "rHand", "rShldr", 0.06},
        End{"hand_l", "humerus_l", "lHand", "lShldr", 0.06}}) {
    const Eigen::Vector3d model = p[topo53().findLink(e.body)] - p[topo53().findLink(e.from_body)];
    const Eigen::Vector3d from = *e.from_bvh ? pose.p_GJ[bvh.findJoint(e.from_bvh)] : o;
    const Eigen::Vector3d bvhp = s * (map.C * (pose.p_GJ[bvh.findJoint(e.bvh)] - from));
    std::cout << e.body << " from " << e.from_body << ": model " << model.transpose() << "  BVH "
              << bvhp.transpose() << "  |d| " << (model - bvhp).norm() << " m, angle "
              << std::acos(model.normalized().dot(bvhp.normalized())) / kDeg << " deg\n";
    EXPECT_LT((model - bvhp).norm(), e.tol_m) << e.body;
    EXPECT_LT(std::acos(model.normalized().dot(bvhp.normalized())), 2 * kDeg) << e.body;
  }
}

}  // namespace retarget_test
}  // namespace somato
