// Tests of `somato inverse-dynamics --platform auto` (tools/cmd_inverse_dynamics.cpp):
// force platforms of a real gait trial (gait-pig.c3d) assigned per contact to the nearest
// foot, by C3D foot markers or by the body origins of the motion, and the bad inputs.
//
// Oracles: the trial's own foot strike / foot off events say plate 1 is the left foot and
// plate 2 the right (tests/core/motion/test_external_loads.cpp checks the core function against
// them); here the loads the command applies must be exactly the reader's plate loads on
// the assigned foot inside its contact and zero outside.
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/motion/c3d.h>
#include <somato/core/motion/external_loads.h>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "legs_model.h"
#include "test_support.h"

#include <cmath>
#include <fstream>

namespace somato {
namespace cmd_id_auto_platforms_test {

std::string bin() { return test::somatoBinary(); }

struct Trial {
  std::string dir, c3d_path, base;
  C3dFile c3d;
};

/// gait-pig.c3d, the model and a still standing motion covering the trial (50 Hz).
Trial setUp(const std::string& data, const std::string& name) {
  Trial t;
  t.c3d_path = data + "/c3d/c3d_org_misc/gait-pig.c3d";
  t.c3d = readC3d(t.c3d_path);
  t.dir = test::tempDir(name);
  std::ofstream(t.dir + "/legs.xml") << test::kTwoLegsXml;
  const std::vector<std::string> names = {"root.px", "root.py", "root.pz",
                                          "root.rx", "root.ry", "root.rz"};
  const int n = t.c3d.frames;
  Eigen::VectorXd time(n);
  Eigen::MatrixXd q = Eigen::MatrixXd::Zero(n, 6);
  for (int f = 0; f < n; ++f) {
    time[f] = f / t.c3d.point_rate_Hz;
    q(f, 1) = 0.9;
  }
  writeSto(makeTable("standing", names, time, q), t.dir + "/q.sto");
  t.base = bin() + " inverse-dynamics --model " + t.dir + "/legs.xml --motion " + t.dir +
           "/q.sto --c3d " + t.c3d_path + " --cutoff 0";
  return t;
}

/// Largest difference between the applied load of `body` in loads.sto and plate `plate`'s
/// load (rotated z-up) over the frames whose sample lies in [first, last], and largest |load|
/// outside.
void compare(const Trial& t, const Table& loads, const std::string& body, int plate, int first,
             int last, double& inside, double& outside) {
  const Eigen::Matrix3d R = labToModelRotation("z-up");
  const C3dForcePlate& fp = t.c3d.force_plates[plate - 1];
  inside = outside = 0;
  for (int f = 0; f < loads.rows(); ++f) {
    const int s = f * t.c3d.analog_per_frame;
    Eigen::Vector3d F, M;
    for (int i = 0; i < 3; ++i) {
      F[i] = loads.data(f, loads.findColumn(body + ".f" + "xyz"[i]));
      M[i] = loads.data(f, loads.findColumn(body + ".m" + "xyz"[i]));
    }
    if (s >= first && s <= last)
      inside = std::max({inside, (F - R * fp.force_N.col(s)).norm() / (1 + F.norm()),
                         (M - R * fp.moment_Nm.col(s)).norm() / (1 + M.norm())});
    else
      outside = std::max({outside, F.norm(), M.norm()});
  }
}

TEST(CmdIdAutoPlatforms, FootMarkersPutEachPlateOnItsFoot) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const Trial t = setUp(data, "cmd_id_auto_markers");
  std::string out;
  ASSERT_EQ(test::run(t.base +
                          " --platform auto --platform-markers "
                          "foot_r=A22:RTOE+A22:RANK,foot_l=A22:LTOE+A22:LANK --out " +
                          t.dir + "/id",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("force platform 1, 0.57-1.1525 s: on 'foot_l' (markers A22:LTOE+A22:LANK"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("force platform 2, 1.03625-1.61125 s: on 'foot_r'"), std::string::npos) << out;
  const Table loads = readSto(t.dir + "/id/loads.sto");
  ASSERT_EQ(loads.rows(), t.c3d.frames);
  double in = 0, outside = 0;
  compare(t, loads, "foot_l", 1, 456, 922, in,
          outside);  // contact samples: the core test's numbers
  EXPECT_LT(in, 1e-9);
  EXPECT_LT(outside, 1e-9);
  compare(t, loads, "foot_r", 2, 829, 1289, in, outside);
  EXPECT_LT(in, 1e-9);
  EXPECT_LT(outside, 1e-9);
}

TEST(CmdIdAutoPlatforms, BodyOriginsFromTheMotionAndFarContacts) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const Trial t = setUp(data, "cmd_id_auto_origins");
  // Put the lab so that plate 1's CoP at mid-contact lies on the floor under foot_l's origin
  // (0, 0.02, -0.09); plate 2 is then 0.57 m ahead of both feet, beyond the 0.25 m limit.
  const Eigen::Matrix3d R = labToModelRotation("z-up");
  const Eigen::Vector3d cop = t.c3d.force_plates[0].cop_m.col((456 + 922) / 2);
  ASSERT_TRUE(cop.allFinite());
  const Eigen::Vector3d origin = Eigen::Vector3d(0, 0, -0.09) - R * cop;
  char o[128];
  std::snprintf(o, sizeof o, "%.17g,%.17g,%.17g", origin.x(), origin.y(), origin.z());
  std::string out;
  ASSERT_EQ(
      test::run(t.base + " --platform auto --lab-origin " + o + " --out " + t.dir + "/id", &out), 0)
      << out;
  EXPECT_NE(out.find("force platform 1, 0.57-1.1525 s: on 'foot_l' (body origin"),
            std::string::npos)
      << out;
  EXPECT_NE(
      out.find("force platform 2, frames 52-81 (1.03625-1.61125 s): loaded, but the nearest body"),
      std::string::npos)
      << out;
  EXPECT_NE(out.find("the load is not applied"), std::string::npos) << out;
  const Table loads = readSto(t.dir + "/id/loads.sto");
  EXPECT_LT(loads.findColumn("foot_r.fx"), 0);  // nothing on foot_r
  double in = 0, outside = 0;
  compare(t, loads, "foot_l", 1, 456, 922, in, outside);
  EXPECT_LT(in, 1e-9);
  EXPECT_LT(outside, 1e-9);
  // A tighter threshold and limit: settable.
  ASSERT_EQ(
      test::run(
          t.base + " --platform auto --lab-origin " + o +
              " --platform-bodies foot_r --platform-distance 0.1 --platform-threshold 50 --out " +
              t.dir + "/id2",
          &out),
      0)
      << out;
  EXPECT_NE(out.find("force platform 1, frames"), std::string::npos) << out;
  EXPECT_NE(out.find("nearest body 'foot_r' (body origin)"), std::string::npos) << out;
  EXPECT_NE(out.find("more than the limit 0.1 m"), std::string::npos) << out;
}

TEST(CmdIdAutoPlatforms, BadInputs) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const Trial t = setUp(data, "cmd_id_auto_bad");
  std::string out;
  EXPECT_EQ(
      test::run(t.base + " --platform auto --platform-bodies foot_r,toe_x --out " + t.dir + "/a",
                &out),
      1);
  EXPECT_NE(out.find("toe_x"), std::string::npos) << out;
  EXPECT_EQ(test::run(t.base + " --platform auto --platform-markers foot_r=A22:RTOE+RHEE --out " +
                          t.dir + "/b",
                      &out),
            1);
  EXPECT_NE(out.find(t.c3d_path), std::string::npos) << out;
  EXPECT_NE(out.find("marker 'RHEE' (for body 'foot_r') is not in POINT:LABELS"), std::string::npos)
      << out;
  EXPECT_EQ(test::run(t.base + " --platform 1=foot_r --platform-distance 0.3 --out " + t.dir + "/c",
                      &out),
            2);
  EXPECT_NE(out.find("--platform-distance needs --platform auto"), std::string::npos) << out;
  EXPECT_EQ(
      test::run(t.base + " --platform auto --platform-threshold -1 --out " + t.dir + "/d", &out),
      2);
  EXPECT_NE(out.find("--platform-threshold must be > 0"), std::string::npos) << out;
  EXPECT_EQ(
      test::run(t.base + " --platform auto --platform-markers foot_r= --out " + t.dir + "/e", &out),
      2);
  EXPECT_NE(out.find("--platform-markers"), std::string::npos) << out;
}

}  // namespace cmd_id_auto_platforms_test
}  // namespace somato
