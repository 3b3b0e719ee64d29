// Tests of `somato ik` with marker maps and lab frames (tools/marker_input.cpp): OpenSim's
// walking trial through the shipped map (every label mapped, y-up detected), a Plug-in-Gait
// C3D with subject prefixes from a z-up lab (detected: the pelvis stands, where the old
// identity made it lie), a C3D without marker data, a synthetic trial in a rotated lab
// (recovered exactly), and bad options and maps.
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/lab_frame.h>
#include <somato/core/motion/trc.h>
#include <somato/plugin/kinematics/marker_ik.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <fstream>

namespace somato {
namespace cmd_ik_maps_test {

std::string bin() { return test::somatoBinary(); }
std::string human() { return test::modelPath("human53.xml"); }
std::string map(const std::string& name) { return test::modelPath("markers/" + name); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double median(const Eigen::VectorXd& v) {
  return median(std::vector<double>(v.data(), v.data() + v.size()));
}

// Column `name` of a table.
Eigen::VectorXd column(const Table& t, const std::string& name) {
  const int c = t.findColumn(name);
  EXPECT_GE(c, 0) << name;
  return c < 0 ? Eigen::VectorXd() : Eigen::VectorXd(t.data.col(c));
}

TEST(CmdIkMaps, OpenSimWalkingTrialThroughTheShippedMap) {
  SOMATO_REQUIRE_SHARED_DATA(shared);
  const std::string trc = shared + "/opensim/gait2392_pipeline/subject01_walk1.trc";
  const std::string dir = test::tempDir("walk");
  std::string out;
  // Without a map nothing matches, and the error says what to do.
  EXPECT_EQ(
      test::run(bin() + " ik --model " + human() + " --markers " + trc + " --out " + dir + "/none",
                &out),
      1);
  EXPECT_NE(out.find("none of the 41 marker names"), std::string::npos) << out;
  EXPECT_NE(out.find("no marker map given"), std::string::npos) << out;

  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + trc + " --marker-map " +
                          map("opensim_gait.map.tsv") + " --out " + dir + "/auto",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("lab frame: up = +y, forward = +x (detected from 410 points"),
            std::string::npos)
      << out;
  EXPECT_EQ(out.find("ignored:"), std::string::npos) << out;  // 0 unmapped labels
  EXPECT_EQ(out.find("differs from"), std::string::npos) << out;
  const Table e = readSto(dir + "/auto/ik_errors.sto");
  ASSERT_EQ(e.rows(), 151);
  std::vector<double> rms;
  for (int f = 0; f < e.rows(); ++f) {
    EXPECT_EQ(e.data(f, 2), 41) << "frame " << f;  // every label is a model marker
    EXPECT_EQ(e.data(f, 4), 0) << "frame " << f;
    rms.push_back(e.data(f, 0));
  }
  // human53 unscaled against a taller subject, cluster markers at first guesses: a few cm.
  std::cout << "subject01_walk1 through opensim_gait.map.tsv: median RMS " << median(rms)
            << " m, max " << *std::max_element(rms.begin(), rms.end()) << " m\n";
  EXPECT_LT(median(rms), 0.05);

  // Against OpenSim's own IK of this trial (its scaled gait2392 model, subject01_walk1_ik.mot,
  // degrees) over the times both cover (0.5-2.5 s): the sagittal joint angles follow the same
  // curves; the offsets come from the unscaled model and the first-guess cluster markers.
  const Table os = readSto(shared + "/opensim/gait2392_pipeline/subject01_walk1_ik.mot");
  const Table ours = readSto(dir + "/auto/coordinates.sto");
  struct Pair {
    const char *opensim, *somato;
    double min_correlation, max_rms_deg;
  };
  for (const Pair& p :
       {Pair{"knee_angle_r", "knee_r.rz", 0.98, 12}, Pair{"knee_angle_l", "knee_l.rz", 0.98, 12},
        Pair{"hip_flexion_r", "hip_r.rz", 0.98, 5}, Pair{"hip_flexion_l", "hip_l.rz", 0.98, 5},
        Pair{"ankle_angle_r", "ankle_r.rz", 0.9, 6}, Pair{"ankle_angle_l", "ankle_l.rz", 0.9, 6}}) {
    const Eigen::VectorXd a = column(os, p.opensim), b = column(ours, p.somato);
    std::vector<double> x, y;
    for (int i = 0; i < os.rows(); ++i) {
      const double t = os.time_s[i];
      if (t > ours.time_s[ours.rows() - 1]) break;
      int k = 0;  // linear interpolation of ours (60 Hz) at OpenSim's time
      while (ours.time_s[k + 1] < t) ++k;
      const double w = (t - ours.time_s[k]) / (ours.time_s[k + 1] - ours.time_s[k]);
      x.push_back(a[i]);
      y.push_back(((1 - w) * b[k] + w * b[k + 1]) * 180 / M_PI);
    }
    ASSERT_GT(x.size(), 100u);
    const Eigen::Map<const Eigen::VectorXd> X(x.data(), x.size()), Y(y.data(), y.size());
    const Eigen::VectorXd xc = X.array() - X.mean(), yc = Y.array() - Y.mean();
    const double correlation = xc.dot(yc) / (xc.norm() * yc.norm());
    const double rms_deg = std::sqrt((X - Y).squaredNorm() / x.size());
    std::cout << p.opensim << " vs " << p.somato << ": correlation " << correlation
              << ", RMS difference " << rms_deg << " deg over " << x.size() << " frames\n";
    EXPECT_GT(correlation, p.min_correlation) << p.opensim;
    EXPECT_LT(rms_deg, p.max_rms_deg) << p.opensim;
  }

  // Explicit axes equal to the detected ones: the same poses, bit for bit.
  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + trc + " --marker-map " +
                          map("opensim_gait.map.tsv") + " --lab-up y --lab-forward +x --out " +
                          dir + "/given",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("lab frame: up = +y, forward = +x (given)"), std::string::npos) << out;
  EXPECT_EQ(test::readFile(dir + "/given/coordinates.sto"),
            test::readFile(dir + "/auto/coordinates.sto"));
}

TEST(CmdIkMaps, PlugInGaitC3dWithSubjectPrefixesFromAZUpLab) {
  SOMATO_REQUIRE_SHARED_DATA(shared);
  const std::string c3d = shared + "/c3d/c3d_org_misc/gait-pig.c3d";
  const std::string dir = test::tempDir("pig");
  std::string out;
  // "A22:RKNE" matches nothing without --strip-prefix; the error says so.
  EXPECT_EQ(
      test::run(bin() + " ik --model " + human() + " --markers " + c3d + " --out " + dir + "/none",
                &out),
      1);
  EXPECT_NE(out.find("none of the 77 marker names"), std::string::npos) << out;
  EXPECT_NE(out.find("--strip-prefix"), std::string::npos) << out;

  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + c3d +
                          " --strip-prefix --marker-map " + map("plug_in_gait.map.tsv") +
                          " --out " + dir + "/auto",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("lab frame: up = +z, forward = +x (detected from"), std::string::npos) << out;
  EXPECT_EQ(out.find("differs from"), std::string::npos) << out;  // C3D labs are z-up
  // The identity (the lab taken as the model's y-up frame) is what made the pose lie.
  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + c3d +
                          " --strip-prefix --lab-up y --lab-forward x --out " + dir + "/yup",
                      &out),
            0)
      << out;
  const Table a = readSto(dir + "/auto/coordinates.sto");
  const Table y = readSto(dir + "/yup/coordinates.sto");
  ASSERT_EQ(a.rows(), 142);
  ASSERT_EQ(y.rows(), 142);
  // Pelvis rotation vector (rad): near zero standing in the model frame with the detected lab,
  // about 90 deg about X (lying) with the identity.
  const Eigen::VectorXd ax = column(a, "pelvis.rx"), az = column(a, "pelvis.rz");
  const Eigen::VectorXd yx = column(y, "pelvis.rx");
  std::cout << "gait-pig pelvis.rx: detected z-up max |rx| " << ax.cwiseAbs().maxCoeff()
            << " rad, as y-up median " << median(yx) << " rad\n";
  EXPECT_LT(ax.cwiseAbs().maxCoeff(), 0.3);
  EXPECT_LT(az.cwiseAbs().maxCoeff(), 0.4);
  EXPECT_GT(std::abs(median(yx)), 1.2);
  // The root is free: both fit the markers equally well (same RMS per frame).
  const Table ea = readSto(dir + "/auto/ik_errors.sto");
  const Table ey = readSto(dir + "/yup/ik_errors.sto");
  ASSERT_EQ(ea.rows(), ey.rows());
  double worst = 0;
  for (int f = 0; f < ea.rows(); ++f)
    worst = std::max(worst, std::abs(ea.data(f, 0) - ey.data(f, 0)));
  EXPECT_LT(worst, 1e-5);
  // The Plug-in-Gait map adds nothing over the identity here: the same poses.
  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + c3d +
                          " --strip-prefix --out " + dir + "/nomap",
                      &out),
            0)
      << out;
  EXPECT_EQ(test::readFile(dir + "/nomap/coordinates.sto"),
            test::readFile(dir + "/auto/coordinates.sto"));
}

TEST(CmdIkMaps, C3dWithoutMarkerDataIsAnError) {
  // 16bitanalog.c3d: every point is (0, 0, 0) with the residual word 0xFFFF (invalid) in all
  // frames; the analog data are real. IK has nothing to fit and says so.
  SOMATO_REQUIRE_SHARED_DATA(shared);
  std::string out;
  EXPECT_EQ(
      test::run(bin() + " ik --model " + human() + " --markers " + shared +
                    "/c3d/c3d_org_misc/16bitanalog.c3d --out " + test::tempDir("16bit") + "/o",
                &out),
      1);
  EXPECT_NE(out.find("16bitanalog.c3d"), std::string::npos) << out;
  EXPECT_NE(out.find("has a position in any of the 237 frames"), std::string::npos) << out;
}

// human53's markers over 8 frames of a knee and hip motion, written in a lab whose up is -x
// and forward +z (v_lab = R^T v_model), in mm, with a map renaming every marker to "S1:M_<name>"
// minus the prefix, and one marker the map creates.
struct RotatedTrial {
  std::string trc, map_file;
  std::vector<Eigen::VectorXd> truth;
};

RotatedTrial writeRotatedTrial(const std::string& dir) {
  Model model = loadModel(human());
  Marker extra;
  extra.name = "RTHX";
  extra.body = "femur_r";
  extra.position_m = Vec3(0.06, -0.25, 0.05);
  model.markers.push_back(extra);
  SomatoSystem sys(model);
  const Eigen::Matrix3d R = labRotationFromAxes("-x", "+z");
  std::vector<std::string> names;
  for (const Marker& m : sys.model().markers) names.push_back(m.name);
  MarkerIk ik(sys, names);
  RotatedTrial r;
  r.trc = dir + "/rotated.trc";
  r.map_file = dir + "/rotated.map.tsv";
  std::ofstream mapf(r.map_file);
  mapf << "# a test map\n";
  TrcFile trc;
  trc.data_rate_Hz = trc.camera_rate_Hz = trc.orig_data_rate_Hz = 100;
  for (const std::string& n : names) {
    trc.marker_names.push_back("S1:M_" + n);
    mapf << "M_" << n << "\t" << n;
    if (n == "RTHX") mapf << "\tbody=femur_r pos=0.06,-0.25,0.05 weight=2";
    mapf << "\n";
  }
  const int frames = 8;
  trc.orig_num_frames = frames;
  trc.frame_numbers.resize(frames);
  trc.time_s.resize(frames);
  trc.positions.resize(frames, 3 * names.size());
  const Topology& topo = sys.topology();
  for (int f = 0; f < frames; ++f) {
    Eigen::VectorXd c = defaultCoordinates(sys.model(), topo);
    c[topo.findCoordinate("knee_r.rz")] = -0.2 - 0.05 * f;
    c[topo.findCoordinate("hip_l.rz")] = 0.1 + 0.04 * f;
    c[topo.findCoordinate("pelvis.ry")] = 0.3;  // facing 17 deg off the lab's forward
    r.truth.push_back(c);
    SimTK::State s = sys.makeDefaultState();
    sys.setCoordinates(s, c);
    sys.system().realize(s, SimTK::Stage::Position);
    const Eigen::MatrixX3d p = ik.markerPositions(s);
    trc.frame_numbers[f] = f + 1;
    trc.time_s[f] = 0.01 * f;
    for (size_t k = 0; k < names.size(); ++k)
      trc.positions.block<1, 3>(f, 3 * k) =
          1000 * (R.transpose() * p.row(k).transpose()).transpose();
  }
  writeTrc(trc, r.trc);
  return r;
}

TEST(CmdIkMaps, RotatedLabAndRenamedMarkersAreRecoveredExactly) {
  const std::string dir = test::tempDir("rotated");
  const RotatedTrial r = writeRotatedTrial(dir);
  std::string out;
  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + r.trc +
                          " --strip-prefix --marker-map " + r.map_file + " --out " + dir + "/ik",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("lab frame: up = -x, forward = +z (detected from"), std::string::npos) << out;
  // A .trc is normally y-up (OpenSim): the detection says it found otherwise.
  EXPECT_NE(out.find("warning: " + r.trc +
                     ": element 'lab frame': the detected up axis -x "
                     "differs from +y"),
            std::string::npos)
      << out;
  EXPECT_EQ(out.find("ignored:"), std::string::npos) << out;
  Model model = loadModel(human());
  const SomatoSystem sys(model);
  const Table q = readSto(dir + "/ik/coordinates.sto");
  const Eigen::MatrixXd c = poseCoordinatesFromTable(q, sys.model(), sys.topology(), "q");
  ASSERT_EQ(c.rows(), 8);
  double worst = 0;
  for (int f = 0; f < 8; ++f)
    for (const char* name : {"knee_r.rz", "hip_l.rz", "pelvis.ry", "pelvis.rx", "pelvis.rz"}) {
      const int k = sys.topology().findCoordinate(name);
      worst = std::max(worst, std::abs(c(f, k) - r.truth[f][k]));
    }
  EXPECT_LT(worst, 1e-7);
  const Table e = readSto(dir + "/ik/ik_errors.sto");
  EXPECT_EQ(e.data(0, 2), static_cast<double>(sys.model().markers.size() + 1));  // + RTHX
  EXPECT_LT(e.data(0, 0), 1e-9);
}

TEST(CmdIkMaps, BadOptionsAndMaps) {
  const std::string dir = test::tempDir("bad");
  const RotatedTrial r = writeRotatedTrial(dir);
  const std::string base = bin() + " ik --model " + human() + " --markers " + r.trc +
                           " --strip-prefix --out " + dir + "/o ";
  std::string out;
  EXPECT_EQ(test::run(base + "--marker-map " + r.map_file + " --lab-forward x", &out), 2);
  EXPECT_NE(out.find("--lab-forward needs --lab-up"), std::string::npos) << out;
  EXPECT_EQ(test::run(base + "--lab-up w", &out), 2);
  EXPECT_NE(out.find("--lab-up: 'w' is not a lab axis"), std::string::npos) << out;
  EXPECT_EQ(test::run(base + "--lab-up z --lab-forward -z", &out), 2);
  EXPECT_NE(out.find("parallel"), std::string::npos) << out;
  EXPECT_EQ(test::run(base + "--marker-map " + dir + "/missing.tsv", &out), 1);
  EXPECT_NE(out.find(dir + "/missing.tsv"), std::string::npos) << out;
  std::ofstream(dir + "/bad.tsv") << "M_RASI RASI\nM_LASI LASII\n";
  EXPECT_EQ(test::run(base + "--marker-map " + dir + "/bad.tsv", &out), 1);
  EXPECT_NE(out.find(dir + "/bad.tsv:2"), std::string::npos) << out;
  EXPECT_NE(out.find("did you mean 'LASI'"), std::string::npos) << out;
  // The same map with a byte order mark, CRLF line ends and blanks instead of tabs: the
  // same poses.
  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + r.trc +
                          " --strip-prefix --marker-map " + r.map_file + " --out " + dir + "/tabs",
                      &out),
            0)
      << out;
  std::string crlf = "\xEF\xBB\xBF";
  for (char ch : test::readFile(r.map_file))
    crlf += ch == '\n'   ? std::string(" \r\n")
            : ch == '\t' ? std::string("   ")
                         : std::string(1, ch);
  std::ofstream(dir + "/crlf.tsv", std::ios::binary) << crlf;
  ASSERT_EQ(
      test::run(bin() + " ik --model " + human() + " --markers " + r.trc +
                    " --strip-prefix --marker-map " + dir + "/crlf.tsv --out " + dir + "/crlf",
                &out),
      0)
      << out;
  EXPECT_EQ(test::readFile(dir + "/crlf/coordinates.sto"),
            test::readFile(dir + "/tabs/coordinates.sto"));
  // A map naming a model marker twice, and an empty map.
  std::ofstream(dir + "/twice.tsv") << "M_RASI RASI\nM_LASI RASI\n";
  EXPECT_EQ(test::run(base + "--marker-map " + dir + "/twice.tsv", &out), 1);
  EXPECT_NE(out.find(dir + "/twice.tsv:2"), std::string::npos) << out;
  EXPECT_NE(out.find("already mapped from 'M_RASI'"), std::string::npos) << out;
  std::ofstream(dir + "/empty.tsv") << "# nothing\n";
  EXPECT_EQ(test::run(base + "--marker-map " + dir + "/empty.tsv", &out), 1);
  EXPECT_NE(out.find("the map has no entries"), std::string::npos) << out;
  // --lab-up alone: up given, forward detected.
  ASSERT_EQ(test::run(base + "--marker-map " + r.map_file + " --lab-up -x", &out), 0) << out;
  EXPECT_NE(out.find("lab frame: up = -x (given), forward = +z (detected"), std::string::npos)
      << out;
  EXPECT_EQ(out.find("differs from"), std::string::npos) << out;  // given: no second guess
}

}  // namespace cmd_ik_maps_test
}  // namespace somato
