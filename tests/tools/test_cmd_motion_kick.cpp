// Tests of `somato motion kick` (tools/cmd_motion.cpp): the files it writes and what they hold,
// read back through the readers (kick.sto and kick_speeds.sto by readSto, kick.trc by readTrc,
// kick.c3d by readC3d): the support foot's contact points on the floor without sliding in single
// support (forward kinematics of kick.sto), peak joint speeds, coordinates within human53's
// ranges and joint limits, the markers' gaps marked missing in both files, TRC and C3D equal,
// the noise RMS against noise-free forward kinematics in the lab frame; `somato ik` on kick.c3d
// with the Plug-in-Gait map recovers the authored joint angles; bad options.
#include <somato/core/io/table.h>
#include <somato/core/model/joint_limit.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/c3d.h>
#include <somato/core/motion/retarget.h>  // linkPoses
#include <somato/core/motion/trc.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace somato {
namespace cmd_motion_kick_test {

constexpr double kRadToDeg = 180.0 / M_PI;

std::string human() { return test::modelPath("human53.xml"); }
std::string pigMap() { return test::modelPath("markers/plug_in_gait.map.tsv"); }

/// Runs the command once for the suite: DIR with the four files.
const std::string& kickDir() {
  static const std::string dir = [] {
    const std::string d = test::tempDir("kick");
    std::string out;
    const int rc = test::run(test::somatoBinary() + " motion kick --model " + human() +
                                 " --marker-map " + pigMap() + " --seed 3 --out " + d,
                             &out);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("281 frames at 100 Hz"), std::string::npos) << out;
    EXPECT_NE(out.find("3 gaps"), std::string::npos) << out;
    return d;
  }();
  return dir;
}

/// Coordinates of `t` as a frames x ncoord matrix in topology order (the file has every one).
Eigen::MatrixXd coordinates(const Table& t, const Topology& topo) {
  Eigen::MatrixXd q(t.rows(), topo.ncoord);
  for (int c = 0; c < topo.ncoord; ++c) {
    const int col = t.findColumn(topo.coordinate_names[c]);
    EXPECT_GE(col, 0) << topo.coordinate_names[c];
    q.col(c) = t.data.col(col);
  }
  return q;
}

TEST(CmdMotionKick, SupportFootStaysFlatAndSpeedsAreThoseOfAKick) {
  const std::string& dir = kickDir();
  for (const char* f : {"kick.sto", "kick_speeds.sto", "kick.trc", "kick.c3d"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  const Model model = loadModel(human());
  const Topology topo = buildTopology(model);
  const Table pose = readSto(dir + "/kick.sto"), speeds = readSto(dir + "/kick_speeds.sto");
  ASSERT_EQ(pose.rows(), 281);
  ASSERT_EQ(speeds.rows(), 281);
  const Eigen::MatrixXd q = coordinates(pose, topo);
  // Single support on the left foot: 1.05-2.35 s (the command's summary line).
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  std::vector<Vec3> ref;
  double height = 0, slide = 0;
  for (int f = 0; f < q.rows(); ++f) {
    const double t = pose.time_s[f];
    if (t < 1.05 - 1e-9 || t > 2.35 + 1e-9) continue;
    linkPoses(topo, q.row(f).transpose(), R, p);
    std::vector<Vec3> c;
    for (const ContactPoint& cp : model.contact_points)
      if (cp.body.back() == 'l') {
        const int l = topo.findLink(cp.body);
        c.push_back(p[l] + R[l] * cp.position_m);
      }
    if (ref.empty()) ref = c;
    for (std::size_t i = 0; i < c.size(); ++i) {
      height = std::max(height, std::abs(c[i].y()));
      slide = std::max(slide, std::hypot(c[i].x() - ref[i].x(), c[i].z() - ref[i].z()));
    }
  }
  std::cout << "kick.sto, single support: support-foot contact points within " << height * 1e3
            << " mm of the floor, slide " << slide * 1e3 << " mm\n";
  EXPECT_LT(height, 5e-3);
  EXPECT_LT(slide, 5e-3);
  EXPECT_LT(height, 1e-6);  // (the file's 17 digits keep the exact placement)
  const double knee = speeds.data.col(speeds.findColumn("knee_r.wz")).maxCoeff() * kRadToDeg;
  const double hip = speeds.data.col(speeds.findColumn("hip_r.wz")).maxCoeff() * kRadToDeg;
  std::cout << "kick_speeds.sto: knee extension peak " << knee << " deg/s, hip flexion peak " << hip
            << " deg/s\n";
  EXPECT_GT(knee, 1500);
  EXPECT_LT(knee, 2000);
  EXPECT_GT(hip, 600);
  EXPECT_LT(hip, 900);
  for (const Joint& J : model.joints)
    for (const CoordinateRange& r : J.ranges) {
      const int c = topo.findCoordinate(J.name + "." + r.coordinate);
      EXPECT_GE(q.col(c).minCoeff(), r.min - 1e-12) << J.name << "." << r.coordinate;
      EXPECT_LE(q.col(c).maxCoeff(), r.max + 1e-12) << J.name << "." << r.coordinate;
    }
  for (const JointLimit& L : model.joint_limits) {
    const int link = topo.findLink(model.joints[model.findJoint(L.joint)].child);
    for (int f = 0; f < q.rows(); ++f) {
      const Vec3 r = q.row(f).segment<3>(topo.links[link].coord_offset).transpose();
      ASSERT_EQ(jointLimitExcess(L, jointAngles(L, rotationFromVector(r))).maxCoeff(), 0)
          << L.joint << " frame " << f;
    }
  }
}

TEST(CmdMotionKick, MarkersAreNoisyWithGapsMarkedMissingInTrcAndC3d) {
  const std::string& dir = kickDir();
  const TrcFile trc = readTrc(dir + "/kick.trc");
  const C3dFile c3d = readC3d(dir + "/kick.c3d");
  EXPECT_TRUE(c3d.warnings.empty());
  ASSERT_EQ(trc.marker_names, c3d.point_labels);
  EXPECT_EQ(trc.markerCount(), 50);  // the Plug-in-Gait map's labels
  EXPECT_GE(trc.findMarker("LMKNE"), 0);
  EXPECT_EQ(trc.units, "mm");
  EXPECT_EQ(c3d.point_units, "mm");
  EXPECT_EQ(trc.data_rate_Hz, 100);
  EXPECT_EQ(c3d.point_rate_Hz, 100);
  ASSERT_EQ(c3d.frames, trc.frames());
  // The same numbers (to float precision) and the same gaps in both files.
  int gaps = 0;
  for (int f = 0; f < trc.frames(); ++f)
    for (int k = 0; k < trc.positions.cols(); ++k) {
      const double a = trc.positions(f, k), b = c3d.points(f, k);
      ASSERT_EQ(std::isnan(a), std::isnan(b)) << f << ' ' << k;
      if (std::isnan(a)) {
        ++gaps;
        continue;
      }
      ASSERT_EQ(b, static_cast<double>(static_cast<float>(a)));
    }
  EXPECT_EQ(gaps, 3 * (8 + 12 + 15));
  for (auto [label, first, count] :
       {std::tuple{"RTOE", 162, 8}, std::tuple{"LKNE", 130, 12}, std::tuple{"LWRB", 190, 15}}) {
    const int m = trc.findMarker(label);
    ASSERT_GE(m, 0);
    EXPECT_FALSE(std::isnan(trc.positions(first - 1, 3 * m))) << label;
    EXPECT_TRUE(std::isnan(trc.positions(first, 3 * m))) << label;
    EXPECT_TRUE(std::isnan(trc.positions(first + count - 1, 3 * m))) << label;
    EXPECT_FALSE(std::isnan(trc.positions(first + count, 3 * m))) << label;
    EXPECT_TRUE(std::isnan(c3d.residuals(first, m))) << label;  // residual word -1
    EXPECT_EQ(c3d.residuals(first - 1, m), 0) << label;
  }
  // The TRC text writes a missing marker as empty fields.
  const std::string text = test::readFile(dir + "/kick.trc");
  EXPECT_NE(text.find("\t\t\t\t"), std::string::npos);
  // Noise against noise-free forward kinematics of kick.sto in the lab (Z up, X forward).
  const Model model = loadModel(human());
  const Topology topo = buildTopology(model);
  const Eigen::MatrixXd q = coordinates(readSto(dir + "/kick.sto"), topo);
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  double sum = 0;
  int n = 0;
  for (int f = 0; f < q.rows(); ++f) {
    linkPoses(topo, q.row(f).transpose(), R, p);
    for (int m = 0; m < trc.markerCount(); ++m) {
      std::string name = trc.marker_names[m];
      if (model.findMarker(name) < 0) {  // the map's Vicon names of the extra markers
        static const std::map<std::string, std::string> vicon = {
            {"LMKNE", "LKNM"}, {"RMKNE", "RKNM"}, {"LMMA", "LANM"}, {"RMMA", "RANM"},
            {"LD1M", "LMT1"},  {"RD1M", "RMT1"},  {"LD5M", "LMT5"}, {"RD5M", "RMT5"},
            {"LP5M", "LMFL"},  {"RP5M", "RMFL"}};
        name = vicon.at(name);
      }
      const Marker& mk = model.markers[model.findMarker(name)];
      const int l = topo.findLink(mk.body);
      const Vec3 w = p[l] + R[l] * mk.position_m;
      const Vec3 lab(w.x(), -w.z(), w.y());
      const Vec3 d = trc.positionM(f, m) - lab;
      if (!d.allFinite()) continue;
      sum += d.squaredNorm();
      ++n;
    }
  }
  const double rms = std::sqrt(sum / n);
  std::cout << "kick.trc: noise RMS (3-D) " << rms * 1e3 << " mm over " << n << " marker-frames\n";
  EXPECT_NEAR(rms, 1e-3, 0.03e-3);
}

TEST(CmdMotionKick, InverseKinematicsOnTheC3dRecoversTheAuthoredAngles) {
  const std::string& dir = kickDir();
  std::string out;
  ASSERT_EQ(test::run(test::somatoBinary() + " ik --model " + human() + " --markers " + dir +
                          "/kick.c3d --marker-map " + pigMap() + " --out " + dir + "/ik",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("up = +z, forward = +x"), std::string::npos) << out;
  const Model model = loadModel(human());
  const Topology topo = buildTopology(model);
  const Table truth = readSto(dir + "/kick.sto"), ik = readSto(dir + "/ik/coordinates.sto");
  ASSERT_EQ(ik.rows(), truth.rows());
  const Table err = readSto(dir + "/ik/ik_errors.sto");
  std::vector<double> rms(err.data.col(err.findColumn("rms_error_m")).data(),
                          err.data.col(err.findColumn("rms_error_m")).data() + err.rows());
  std::sort(rms.begin(), rms.end());
  const double median = rms[rms.size() / 2];
  // Angle of the rotation between the authored and the recovered R_FM, and the difference of
  // the ZXY flexion angle, per key joint over all frames (deg).
  std::string report;
  for (const char* j : {"pelvis", "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l"}) {
    double worst = 0, flex = 0;
    for (int f = 0; f < truth.rows(); ++f) {
      Vec3 a, b;
      for (int k = 0; k < 3; ++k) {
        const std::string c = std::string(j) + ".r" + "xyz"[k];
        a[k] = truth.data(f, truth.findColumn(c));
        b[k] = ik.data(f, ik.findColumn(c));
      }
      const Mat3 Ra = rotationFromVector(a), Rb = rotationFromVector(b);
      worst = std::max(worst, vectorFromRotation(Ra.transpose() * Rb).norm() * kRadToDeg);
      flex = std::max(
          flex, std::abs(anglesFromRotation("ZXY", Ra)[0] - anglesFromRotation("ZXY", Rb)[0]) *
                    kRadToDeg);
    }
    report += std::string(" ") + j + " " + std::to_string(worst).substr(0, 4) + " (flexion " +
              std::to_string(flex).substr(0, 4) + ")";
    EXPECT_LT(flex, 3.0) << j;
    EXPECT_LT(worst, 6.0) << j;
  }
  std::cout << "somato ik on kick.c3d: median marker RMS " << median * 1e3
            << " mm; largest rotation error, deg:" << report << '\n';
  EXPECT_LT(median, 2.5e-3);  // noise 1 mm; the unsolved vertebrae and neck add ~1 mm
  EXPECT_GT(median, 0.5e-3);
}

TEST(CmdMotionKick, OptionsAreCheckedAndHelpIsPrinted) {
  const std::string bin = test::somatoBinary();
  const std::string dir = test::tempDir("kick_bad");
  std::string out;
  EXPECT_EQ(test::run(bin + " motion kick --help", &out), 0);
  EXPECT_NE(out.find("usage: somato motion kick"), std::string::npos) << out;
  EXPECT_EQ(
      test::run(bin + " motion kick --model " + human() + " --out " + dir + " --rate 0", &out), 2);
  EXPECT_NE(out.find("--rate"), std::string::npos) << out;
  EXPECT_EQ(test::run(bin + " motion kick --model " + human(), &out), 2);
  EXPECT_NE(out.find("--out"), std::string::npos) << out;
  EXPECT_EQ(
      test::run(bin + " motion kick --model " + human() + " --out " + dir + " --noise -1", &out),
      2);
  EXPECT_EQ(
      test::run(bin + " motion kick --model " + test::modelPath("arm_biceps.xml") + " --out " + dir,
                &out),
      1);
  EXPECT_NE(out.find("pelvis"), std::string::npos) << out;
  // 200 Hz: twice the frames, gaps twice as long.
  ASSERT_EQ(
      test::run(bin + " motion kick --model " + human() + " --out " + dir + " --rate 200", &out), 0)
      << out;
  const C3dFile c = readC3d(dir + "/kick.c3d");
  EXPECT_EQ(c.frames, 561);
  EXPECT_EQ(c.point_rate_Hz, 200);
  EXPECT_EQ(c.pointCount(), 58);  // every human53 marker without a map
  EXPECT_EQ((c.points.array().isNaN()).count(), 3 * 2 * (8 + 12 + 15));
}

}  // namespace cmd_motion_kick_test
}  // namespace somato
