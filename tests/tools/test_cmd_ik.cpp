// Tests of tools/cmd_ik.cpp: `somato ik` on a synthetic TRC of human53 (markers from forward
// kinematics of a known pose sequence, in mm); coordinates.sto recovers the poses and loads as
// a pose table; ik_errors.sto; unknown names, NaN-only frames, truncated files, bad options.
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
// frame 5 has every marker missing; an extra marker "EXTRA" the model does not have.
TrcFile makeTrc(const SomatoSystem& sys, std::vector<Eigen::VectorXd>& truth) {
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
      trc.positions.block<1, 3>(f, 3 * k) = (f == 5 || k + 1 == names.size())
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

}  // namespace cmd_ik_test
}  // namespace somato
