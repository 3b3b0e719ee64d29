// Tests of tools/cmd_ik.cpp: `somato ik` on a synthetic TRC of human53 (markers from forward
// kinematics of a known pose sequence, in mm); coordinates.sto recovers the poses and loads as
// a pose table; ik_errors.sto; unknown names, NaN-only frames, truncated files, bad options;
// the quality report: all markers at the origin fail with the reason, a displaced marker is
// named and --strict exits 3, marker_errors.sto equals a recomputation from coordinates.sto.
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/trc.h>
#include <somato/plugin/kinematics/marker_ik.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>
#include <fstream>

namespace somato {
namespace cmd_ik_test {

std::string bin() { return test::somatoBinary(); }
std::string human() { return test::modelPath("human53.xml"); }

// A TRC (mm) of human53's markers over 12 frames where the knees, hips and pelvis move;
// frame 5 has every marker missing (unless !gap); an extra marker "EXTRA" the model does not
// have.
TrcFile makeTrc(const SomatoSystem& sys, std::vector<Eigen::VectorXd>& truth, bool gap = true) {
  const Topology& topo = sys.topology();
  std::vector<std::string> names;
  for (const Marker& m : sys.model().markers) names.push_back(m.name);
  names.push_back("EXTRA");
  MarkerIk ik(sys, names);
  TrcFile trc;
  trc.name = "synthetic.trc";
  trc.data_rate_Hz = trc.camera_rate_Hz = trc.orig_data_rate_Hz = 100;
  trc.units = "mm";
  trc.unit_to_m = 1e-3;
  trc.marker_names = names;
  const int n = 12;
  trc.orig_num_frames = n;
  trc.frame_numbers.resize(n);
  trc.time_s.resize(n);
  trc.positions.resize(n, 3 * names.size());
  for (int f = 0; f < n; ++f) {
    Eigen::VectorXd c = defaultCoordinates(sys.model(), topo);
    const double t = 0.01 * f;
    c[topo.findCoordinate("knee_r.rz")] = -0.3 - 0.5 * t;
    c[topo.findCoordinate("hip_l.rz")] = 0.2 + t;
    c[topo.findCoordinate("pelvis.px")] = 0.5 * t;
    c[topo.findCoordinate("pelvis.ry")] = 0.1;
    truth.push_back(c);
    SimTK::State s = sys.makeDefaultState();
    sys.setCoordinates(s, c);
    sys.system().realize(s, SimTK::Stage::Position);
    const Eigen::MatrixX3d p = ik.markerPositions(s);
    trc.frame_numbers[f] = f + 1;
    trc.time_s[f] = t;
    for (size_t k = 0; k < names.size(); ++k)
      trc.positions.block<1, 3>(f, 3 * k) = ((gap && f == 5) || k + 1 == names.size())
                                                ? Eigen::RowVector3d::Constant(std::nan(""))
                                                : Eigen::RowVector3d(1000 * p.row(k));
  }
  return trc;
}

TEST(CmdIk, RecoversPosesFromTrcInMillimetres) {
  SomatoSystem sys(loadModel(human()));
  std::vector<Eigen::VectorXd> truth;
  const TrcFile trc = makeTrc(sys, truth);
  const std::string dir = test::tempDir("cmd_ik");
  writeTrc(trc, dir + "/trial.trc");
  std::string out;
  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir +
                          "/trial.trc --weight RKNE=2,LKNE=2 --out " + dir + "/ik",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("not in the model, ignored: EXTRA"), std::string::npos) << out;
  EXPECT_NE(out.find("frame 5"), std::string::npos) << out;
  EXPECT_NE(out.find("no-data"), std::string::npos) << out;
  const Table q = readSto(dir + "/ik/coordinates.sto");
  const Eigen::MatrixXd c =
      poseCoordinatesFromTable(q, sys.model(), sys.topology(), "coordinates.sto");
  ASSERT_EQ(c.rows(), 11);  // frame 5 (no markers) left out
  EXPECT_NEAR(q.time_s[5], 0.06, 1e-12);
  const Table e = readSto(dir + "/ik/ik_errors.sto");
  ASSERT_EQ(e.rows(), 12);
  double worst = 0;
  for (int f = 0; f < 12; ++f) {
    if (f == 5) {
      EXPECT_EQ(e.data(f, 4), static_cast<int>(StatusCode::NoData));  // 9, no markers
      continue;
    }
    const int row = f < 5 ? f : f - 1;
    EXPECT_EQ(e.data(f, 4), 0) << "frame " << f;
    EXPECT_EQ(e.data(f, 2), static_cast<int>(sys.model().markers.size()));
    EXPECT_LT(e.data(f, 0), 1e-9);  // RMS (m); the file was in mm
    for (const char* name : {"knee_r.rz", "hip_l.rz", "pelvis.px", "pelvis.ry"}) {
      const int k = sys.topology().findCoordinate(name);
      worst = std::max(worst, std::abs(c(row, k) - truth[f][k]));
    }
  }
  EXPECT_LT(worst, 1e-7);
  // The Assembler gives the same poses.
  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir +
                          "/trial.trc --solver assembler --out " + dir + "/ika",
                      &out),
            0)
      << out;
  const Eigen::MatrixXd ca = poseCoordinatesFromTable(readSto(dir + "/ika/coordinates.sto"),
                                                      sys.model(), sys.topology(), "a");
  const int knee = sys.topology().findCoordinate("knee_r.rz");
  EXPECT_NEAR(ca(10, knee), c(10, knee), 1e-6);
}

TEST(CmdIk, BadInputs) {
  SomatoSystem sys(loadModel(human()));
  std::vector<Eigen::VectorXd> truth;
  TrcFile trc = makeTrc(sys, truth);
  const std::string dir = test::tempDir("cmd_ik_bad");
  std::string out;
  // No marker name matches.
  TrcFile none = trc;
  for (std::string& n : none.marker_names) n = "X" + n;
  writeTrc(none, dir + "/none.trc");
  EXPECT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir + "/none.trc --out " +
                          dir + "/o",
                      &out),
            1);
  EXPECT_NE(out.find("none of the 59 marker names"), std::string::npos) << out;
  // Truncated TRC (header only).
  writeTrc(trc, dir + "/t.trc");
  const std::string text = test::readFile(dir + "/t.trc");
  std::ofstream(dir + "/trunc.trc") << text.substr(0, text.find("X1"));
  EXPECT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir + "/trunc.trc --out " +
                          dir + "/o",
                      &out),
            1);
  EXPECT_NE(out.find("trunc.trc"), std::string::npos) << out;
  // Unknown weight name, bad weight file line, bad solver, unknown extension.
  EXPECT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir +
                          "/t.trc --weight RKNEE=2 --out " + dir + "/o",
                      &out),
            1);
  EXPECT_NE(out.find("RKNEE"), std::string::npos) << out;
  std::ofstream(dir + "/w.tsv") << "# weights\nRKNE 2\nLKNE two\n";
  EXPECT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir + "/t.trc --weights " +
                          dir + "/w.tsv --out " + dir + "/o",
                      &out),
            1);
  EXPECT_NE(out.find("w.tsv:3"), std::string::npos) << out;
  EXPECT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir +
                          "/t.trc --solver newton --out " + dir + "/o",
                      &out),
            2);
  EXPECT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir + "/t.txt --out " +
                          dir + "/o",
                      &out),
            1);
  EXPECT_NE(out.find("expected .trc or .c3d"), std::string::npos) << out;
}

TEST(CmdIk, AllMarkersAtOriginFailWithTheReason) {
  // Every marker of every frame at (0,0,0) (what some exporters write for an empty trial):
  // the automatic lab frame cannot be found (exit 1, the reason); with the lab axes given,
  // every frame fails as degenerate, exit status 1, the reason on stderr and in ik_quality.txt.
  SomatoSystem sys(loadModel(human()));
  const std::string nm = std::to_string(sys.model().markers.size());
  std::vector<Eigen::VectorXd> truth;
  TrcFile trc = makeTrc(sys, truth, false);
  trc.positions.setZero();
  const std::string dir = test::tempDir("cmd_ik_origin");
  writeTrc(trc, dir + "/zero.trc");
  std::string out;
  EXPECT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir + "/zero.trc --out " +
                          dir + "/auto",
                      &out),
            1);
  EXPECT_NE(out.find("cannot detect the lab frame: the "), std::string::npos) << out;
  EXPECT_NE(out.find(" usable points of the trial are collinear or coincide"), std::string::npos)
      << out;
  EXPECT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir +
                          "/zero.trc --lab-up y --lab-forward x --out " + dir + "/ik",
                      &out),
            1);
  EXPECT_NE(out.find("frame 0 (time 0 s): no-data: all " + nm +
                     " markers within 0.0 mm of (0, 0, 0) m: no usable data"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("12 frames, 0 with warnings, 12 failed; no solved frame"), std::string::npos)
      << out;
  EXPECT_NE(out.find("quality warning: 12 of 12 frames failed, their markers all at one point"),
            std::string::npos)
      << out;
  const Table e = readSto(dir + "/ik/ik_errors.sto");
  ASSERT_EQ(e.rows(), 12);
  for (int f = 0; f < 12; ++f) EXPECT_EQ(e.data(f, 4), static_cast<int>(StatusCode::NoData));
  const std::string report = test::readFile(dir + "/ik/ik_quality.txt");
  EXPECT_NE(report.find("[degenerate-frames] 12 of 12 frames failed"), std::string::npos) << report;
  EXPECT_NE(report.find("verdict: NOT acceptable"), std::string::npos) << report;
}

TEST(CmdIk, DisplacedMarkerIsNamedAndStrictFails) {
  SomatoSystem sys(loadModel(human()));
  std::vector<Eigen::VectorXd> truth;
  TrcFile trc = makeTrc(sys, truth, false);
  const std::string dir = test::tempDir("cmd_ik_strict");
  writeTrc(trc, dir + "/clean.trc");
  std::string out;
  // Clean trial: acceptable, --strict exits 0.
  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir +
                          "/clean.trc --strict --out " + dir + "/clean",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("quality acceptable"), std::string::npos) << out;
  EXPECT_NE(test::readFile(dir + "/clean/ik_quality.txt").find("verdict: acceptable"),
            std::string::npos);
  // RKNE 10 cm off (x, in mm) in every frame.
  int rkne = -1;
  for (size_t k = 0; k < trc.marker_names.size(); ++k)
    if (trc.marker_names[k] == "RKNE") rkne = static_cast<int>(k);
  ASSERT_GE(rkne, 0);
  trc.positions.col(3 * rkne) += Eigen::VectorXd::Constant(trc.positions.rows(), 100.0);
  writeTrc(trc, dir + "/off.trc");
  ASSERT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir + "/off.trc --out " +
                          dir + "/off",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("quality warning: marker RKNE: error up to"), std::string::npos) << out;
  EXPECT_NE(out.find("above its expected 4.0 cm in 12 of 12 frames"), std::string::npos) << out;
  EXPECT_NE(out.find("max marker error"), std::string::npos) << out;
  EXPECT_NE(out.find("(RKNE, frame "), std::string::npos) << out;
  const int rc = test::run(bin() + " ik --model " + human() + " --markers " + dir +
                               "/off.trc --strict --out " + dir + "/strict",
                           &out);
  EXPECT_EQ(rc, 3) << out;
  EXPECT_NE(out.find("--strict: 1 quality warning(s), exit status 3"), std::string::npos) << out;
  // A marker map that expects RKNE to be up to 10 cm off (its max_error): no warning.
  std::ofstream(dir + "/rkne.map.tsv") << "# experimental model\nRKNE RKNE max_error=0.1\n";
  EXPECT_EQ(test::run(bin() + " ik --model " + human() + " --markers " + dir +
                          "/off.trc --strict --marker-map " + dir + "/rkne.map.tsv --out " + dir +
                          "/mapped",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("max marker error 6.1 cm (RKNE, frame 11); quality acceptable"),
            std::string::npos)
      << out;
  EXPECT_NE(test::readFile(dir + "/mapped/ik_quality.txt").find("100.00"), std::string::npos);
  // Every output was written before the exit.
  for (const char* f : {"coordinates.sto", "ik_errors.sto", "marker_errors.sto", "ik_quality.txt"})
    EXPECT_FALSE(test::readFile(dir + "/strict/" + f).empty()) << f;

  // marker_errors.sto: per frame and marker |p - o| from the poses in coordinates.sto (the
  // EXTRA column is not there: not in the model).
  const Table me = readSto(dir + "/off/marker_errors.sto");
  const Table q = readSto(dir + "/off/coordinates.sto");
  const Eigen::MatrixXd c =
      poseCoordinatesFromTable(q, sys.model(), sys.topology(), "coordinates.sto");
  ASSERT_EQ(me.rows(), 12);
  const int nm = static_cast<int>(sys.model().markers.size());
  ASSERT_EQ(static_cast<int>(me.labels.size()), nm);
  std::vector<std::string> names(trc.marker_names.begin(), trc.marker_names.end() - 1);
  MarkerIk ik(sys, names);
  double worst = 0, rkne_min = 1;
  const std::string report = test::readFile(dir + "/off/ik_quality.txt");
  for (int f = 0; f < 12; ++f) {
    SimTK::State s = sys.makeDefaultState();
    sys.setCoordinates(s, c.row(f).transpose());
    sys.system().realize(s, SimTK::Stage::Position);
    const Eigen::MatrixX3d p = ik.markerPositions(s);
    for (int k = 0; k < nm; ++k) {
      ASSERT_EQ(me.labels[k], names[k]);
      const double e = (p.row(k) - 1e-3 * trc.positions.block<1, 3>(f, 3 * k)).norm();
      worst = std::max(worst, std::abs(me.data(f, k) - e));
      if (k == rkne) rkne_min = std::min(rkne_min, me.data(f, k));
    }
  }
  EXPECT_LT(worst, 1e-9);  // 17 digits in the .sto files; the TRC in mm
  EXPECT_GT(rkne_min, 0.04);
  EXPECT_NE(report.find("[marker-error] marker RKNE"), std::string::npos) << report;
}

}  // namespace cmd_ik_test
}  // namespace somato
