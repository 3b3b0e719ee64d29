// Tests for the BVH reader and forward kinematics (core/src/motion/bvh.cpp).
#include <somato/core/motion/bvh.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "test_support.h"

namespace somato {
namespace bvh_test {

using test::expectInputError;

// Root at (1, 2, 3) turned 90 deg about Z; child "arm" offset (0, 1, 0) with channels
// X then Y; its End Site offset (0, 0, 1). Frame 2 uses the opposite order on a second
// child "leg" (Y then X) to tell the orders apart.
const char* kTiny = R"(HIERARCHY
ROOT hips
{
  OFFSET 9 9 9
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT arm
  {
    OFFSET 0 1 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 0 1
    }
  }
  JOINT leg
  {
    OFFSET 0 -1 0
    CHANNELS 3 Yrotation Xrotation Zrotation
    End Site
    {
      OFFSET 0 0 1
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.01
1 2 3 90 0 0 0 0 0 0 0 0
1 2 3 0 0 0 90 90 0 90 90 0
)";

TEST(Bvh, ParsesHierarchyAndMotion) {
  const BvhFile b = parseBvh(kTiny, "tiny.bvh");
  ASSERT_EQ(b.jointCount(), 3);
  EXPECT_EQ(b.channel_count, 12);
  EXPECT_EQ(b.frames(), 2);
  EXPECT_EQ(b.frame_time_s, 0.01);
  EXPECT_EQ(b.joints[1].name, "arm");
  EXPECT_EQ(b.joints[1].parent, 0);
  EXPECT_EQ(b.joints[2].parent, 0);
  EXPECT_EQ(b.joints[2].first_channel, 9);
  EXPECT_EQ(b.joints[2].channels[0], BvhChannel::Yrotation);
  ASSERT_EQ(b.joints[1].end_sites.size(), 1u);
  EXPECT_EQ(b.joints[1].end_sites[0], Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(b.joints[0].offset, Eigen::Vector3d(9, 9, 9));
}

TEST(Bvh, ForwardKinematicsMatchesClosedForm) {
  const BvhFile b = parseBvh(kTiny, "tiny.bvh");
  BvhPose pose;
  // Frame 0: Rz(90) maps x->y, y->-x. Root translation = position channels (offset 9 9 9
  // is the rest position, not added). arm origin = (1,2,3) + Rz(0,1,0) = (0,2,3); its end
  // site = (0,2,3) + Rz(0,0,1) = (0,2,4); leg origin = (1,2,3) + Rz(0,-1,0) = (2,2,3).
  bvhPose(b, 0, pose);
  const double tol = 1e-12;
  EXPECT_LT((pose.p_GJ[0] - Eigen::Vector3d(1, 2, 3)).norm(), tol);
  EXPECT_LT((pose.p_GJ[1] - Eigen::Vector3d(0, 2, 3)).norm(), tol);
  EXPECT_LT((pose.p_GJ[2] - Eigen::Vector3d(2, 2, 3)).norm(), tol);
  EXPECT_LT((bvhEndSitePosition(b, pose, 1) - Eigen::Vector3d(0, 2, 4)).norm(), tol);
  Eigen::Matrix3d Rz;
  Rz << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_LT((pose.R_GJ[1] - Rz).norm(), tol);
  // Frame 1: arm R = Rx(90) Ry(90): (0,0,1) -> Ry -> (1,0,0) -> Rx -> (1,0,0);
  //          leg R = Ry(90) Rx(90): (0,0,1) -> Rx -> (0,-1,0) -> Ry -> (0,-1,0).
  bvhPose(b, 1, pose);
  EXPECT_LT((bvhEndSitePosition(b, pose, 1) - Eigen::Vector3d(1 + 1, 2 + 1, 3)).norm(), tol);
  EXPECT_LT((bvhEndSitePosition(b, pose, 2) - Eigen::Vector3d(1, 2 - 1 - 1, 3)).norm(), tol);
  EXPECT_LT((pose.R_PJ[1] * pose.R_PJ[1].transpose() - Eigen::Matrix3d::Identity()).norm(), tol);
  EXPECT_LT((pose.t_PJ[1] - Eigen::Vector3d(0, 1, 0)).norm(), tol);
  EXPECT_THROW(bvhPose(b, 2, pose), std::out_of_range);
}

struct KickCase {
  const char* file;
  int joints, channels, frames;
  const char* root;
  const char* right_toe;  // joint whose End Site is the toe
  const char* left_toe;
};

TEST(Bvh, SharedKickFiles) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  // Joint, channel and frame counts as in the files (grep: ROOT+JOINT lines, CHANNELS sums,
  // "Frames:" lines).
  const KickCase cases[] = {
      {"mocap_kick/cmu_bvh/cmu_10_01.bvh", 43, 132, 802, "hip", "rFoot", "lFoot"},
      {"mocap_kick/cmu_bvh/cmu_10_03.bvh", 43, 132, 363, "hip", "rFoot", "lFoot"},
      {"mocap_kick/mass_snu/mass_kick.bvh", 37, 114, 231, "Character1_Hips",
       "Character1_RightToeBase", "Character1_LeftToeBase"}};
  for (const KickCase& c : cases) {
    SCOPED_TRACE(c.file);
    const BvhFile b = readBvh(data + "/" + c.file);
    EXPECT_EQ(b.jointCount(), c.joints);
    EXPECT_EQ(b.channel_count, c.channels);
    EXPECT_EQ(b.frames(), c.frames);
    EXPECT_NEAR(b.frame_time_s, 0.00833333, 1e-9);
    EXPECT_EQ(b.joints[0].name, c.root);
    ASSERT_EQ(b.joints[0].channels.size(), 6u);
    // Both rotation orders of the shared files: CMU root ZYX, MASS root ZXY; others ZXY.
    const bool cmu = std::string(c.file).find("cmu") != std::string::npos;
    EXPECT_EQ(b.joints[0].channels[4], cmu ? BvhChannel::Yrotation : BvhChannel::Xrotation);
    EXPECT_EQ(b.joints[1].channels[1], BvhChannel::Xrotation);

    // Toe speeds by forward kinematics (file units / s); the kicking foot is the faster.
    const int r = b.findJoint(c.right_toe), l = b.findJoint(c.left_toe);
    ASSERT_GE(r, 0);
    ASSERT_GE(l, 0);
    BvhPose pose;
    std::vector<Eigen::Vector3d> pr, pl;
    for (int f = 0; f < b.frames(); ++f) {
      bvhPose(b, f, pose);
      pr.push_back(bvhEndSitePosition(b, pose, r));
      pl.push_back(bvhEndSitePosition(b, pose, l));
      // Rigid segments: each joint stays at |offset| from its parent.
      for (int j = 1; j < b.jointCount(); ++j) {
        const double d = (pose.p_GJ[j] - pose.p_GJ[b.joints[j].parent]).norm();
        ASSERT_NEAR(d, b.joints[j].offset.norm(), 1e-9 * (1 + d));
      }
    }
    // Frame 1 of the CMU conversions is a rest pose, not motion: skipped.
    // Speeds by central differences over +-h frames (h = 5, 42 ms at 120 Hz): single-frame
    // differences of these files are dominated by jitter (up to 10x the smoothed value).
    const int h = 5;
    const std::size_t first = (cmu ? 1 : 0) + h;
    auto speeds = [&](const std::vector<Eigen::Vector3d>& p) {
      std::vector<double> v;
      for (std::size_t f = first; f + h < p.size(); ++f)
        v.push_back((p[f + h] - p[f - h]).norm() / (2 * h * b.frame_time_s));
      return v;
    };
    const std::vector<double> vr = speeds(pr), vl = speeds(pl);
    const double max_r = *std::max_element(vr.begin(), vr.end());
    const double max_l = *std::max_element(vl.begin(), vl.end());
    const std::vector<double>& v = max_r >= max_l ? vr : vl;
    const int peak = static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
    std::vector<double> sorted = v;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double t_peak = (first + peak) * b.frame_time_s;
    const double other = std::min(max_r, max_l);
    std::cout << c.file << ": kicking foot " << (max_r >= max_l ? "right" : "left")
              << ", peak toe speed " << v[peak] << " units/s at frame " << first + peak + 1
              << " (t = " << t_peak << " s of " << b.frames() * b.frame_time_s << " s), median "
              << median << ", other foot's peak " << other << "\n";
    RecordProperty(std::string("peak_time_s_") + (cmu ? std::string(c.file).substr(22, 5) : "mass"),
                   std::to_string(t_peak));
    // The kick is a burst inside the trial: the peak is neither at the ends nor a blip of
    // one frame (neighbours are fast too), and far above the typical speed.
    const int n = static_cast<int>(v.size());
    EXPECT_GT(peak, n / 10);
    EXPECT_LT(peak, n * 9 / 10);
    ASSERT_TRUE(peak > 0 && peak + 1 < n);
    EXPECT_GT(v[peak], 2.5 * median);
    EXPECT_GT(v[peak], 1.25 * other);  // measured ratios 2.0, 1.47, 8.6
    EXPECT_GT(std::min(v[peak - 1], v[peak + 1]), 0.5 * v[peak]);
  }
}

TEST(Bvh, BadInput) {
  expectInputError([] { readBvh("/nonexistent/k.bvh"); }, {"/nonexistent/k.bvh", "cannot read the BVH file: the file does not exist"});
  const std::string s = kTiny;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = s;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  expectInputError(
      [&] {
        parseBvh(with("Xrotation Yrotation Zrotation", "Xrotation Wrotation Zrotation"), "c.bvh");
      },
      {"c.bvh:9", "'Wrotation' is not a channel name"});
  expectInputError([&] { parseBvh(with("OFFSET 0 1 0", "OFFSET 0 x 0"), "o.bvh:8"); },
                   {"'x' is not a finite number"});
  expectInputError([&] { parseBvh(with("Frames: 2", "Frames: 3"), "f.bvh"); },
                   {"f.bvh", "Frames: says 3 but the file has 2"});
  expectInputError([&] { parseBvh(with("90 90 0 90 90 0", "90 90 0 90 90"), "r.bvh"); },
                   {"r.bvh:29", "frame 2 has 11 values, the hierarchy has 12 channels"});
  expectInputError([&] { parseBvh(with("1 2 3 90 0 0", "1 2 nan 90 0 0"), "n.bvh"); },
                   {"n.bvh:28", "'nan' is not a finite number"});
  expectInputError([&] { parseBvh(with("MOTION", "MOTIONLESS"), "m.bvh"); }, {"m.bvh"});
  expectInputError([&] { parseBvh(with("  }\n}\nMOTION", "  }\nMOTION"), "b.bvh"); },
                   {"b.bvh", "unbalanced braces"});
  expectInputError([&] { parseBvh(with("Frame Time: 0.01", "Frame Time: -1"), "t.bvh"); },
                   {"t.bvh:27", "Frame Time"});
  expectInputError([&] { parseBvh(with("JOINT leg", "JOINT arm"), "d.bvh"); },
                   {"d.bvh:15", "duplicate joint name 'arm'"});
}

TEST(Bvh, WrongMagicAndTruncatedHierarchy) {
  // A .trc file and the first bytes of a C3D file given as BVH.
  expectInputError([] { parseBvh("PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\n100\n", "trc.bvh"); },
                   {"trc.bvh", "no HIERARCHY section"});
  std::string c3d("\x02\x50\x1a\x00\x00\x00\x01\x00", 8);
  c3d += std::string(504, '\0');
  expectInputError([&] { parseBvh(c3d, "c3d.bvh"); }, {"c3d.bvh", "HIERARCHY"});
  // Text before HIERARCHY.
  expectInputError([] { parseBvh(std::string("junk\n") + kTiny, "j.bvh"); },
                   {"j.bvh:1", "must start with HIERARCHY"});
  // Cut inside the hierarchy (no MOTION), and cut after the MOTION keyword.
  const std::string s = kTiny;
  expectInputError([&] { parseBvh(s.substr(0, s.find("JOINT leg")), "h.bvh"); },
                   {"h.bvh", "no MOTION section"});
  expectInputError([&] { parseBvh(s.substr(0, s.find("Frames:")), "m.bvh"); },
                   {"m.bvh", "no 'Frames:' line"});
  expectInputError([&] { parseBvh(s.substr(0, s.find("Frame Time")), "t.bvh"); },
                   {"t.bvh", "no 'Frame Time:' line"});
}

TEST(Bvh, EveryTruncationLoadsAllFramesOrFailsClearly) {
  // Each prefix of a valid file: an InputError naming the file, or all the frames that
  // "Frames:" announces with the hierarchy's channel count (never fewer frames silently).
  const std::string s = kTiny;
  int loaded = 0, rejected = 0;
  for (std::size_t n = 0; n < s.size(); ++n) {
    SCOPED_TRACE(n);
    try {
      const BvhFile b = parseBvh(s.substr(0, n), "cut.bvh");
      ++loaded;
      EXPECT_EQ(b.frames(), 2);
      EXPECT_EQ(b.motion.cols(), 12);
      EXPECT_EQ(b.joints.size(), 3u);
    } catch (const InputError& e) {
      ++rejected;
      EXPECT_NE(std::string(e.what()).find("cut.bvh"), std::string::npos) << e.what();
    }
  }
  // Only the cuts inside the last number of the last row load (a cut there cannot be told
  // from a shorter number: "90" cut to "9").
  EXPECT_GE(loaded, 1);
  EXPECT_LE(loaded, 3);
  EXPECT_GT(rejected, 400);
}

TEST(Bvh, ImplausibleChannelValuesAreRejectedWithTheirLine) {
  std::string text = kTiny;
  text.replace(text.find("1 2 3 90 0 0"), 1, "1e308");
  expectInputError([&] { parseBvh(text, "far.bvh"); },
                   {"far.bvh:28", "frame 1, value 1: 1e308 is beyond 1e7"});
}

}  // namespace bvh_test
}  // namespace somato
