// Tests of `somato kinematics` (tools/cmd_kinematics.cpp): the virtual links balanced per frame
// as the analysis balances them (against Analysis::run's wire lengths), held fixed (against the
// library's lengths at the default link poses), and the musculotendon units' lengths and speeds
// (sums of their wires, central differences, a textbook ankle action on human53).
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/model/musculotendon.h>
#include <somato/core/motion/synthetic_motion.h>
#include <somato/plugin/analysis/analysis.h>
#include <somato/plugin/kinematics/kinematics.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <fstream>

namespace somato {
namespace cmd_kinematics_test {

using test::modelPath;
using test::run;

std::string bin() { return test::somatoBinary(); }

int column(const Table& t, const std::string& label) {
  for (size_t i = 0; i < t.labels.size(); ++i)
    if (t.labels[i] == label) return static_cast<int>(i);
  ADD_FAILURE() << "no column " << label;
  return 0;
}

/// A pose file of `n` frames (1 s apart) with one coordinate going linearly from a to b.
std::string writeSweep(const std::string& path, const std::string& coordinate, double a, double b,
                       int n) {
  std::ofstream f(path);
  f << "pose\nversion=1\nendheader\ntime\t" << coordinate << "\n";
  f.precision(17);
  for (int k = 0; k < n; ++k) f << k << "\t" << a + (b - a) * k / (n - 1) << "\n";
  return path;
}

std::string kinematics(const std::string& model, const std::string& pose, const std::string& out,
                       const std::string& extra = "") {
  std::string log;
  EXPECT_EQ(run(bin() + " kinematics --model " + model + " --pose " + pose + " --out " + out + " " +
                    extra,
                &log),
            0)
      << log;
  return log;
}

/// units.sto's columns are the sums of lengths.sto's over musculotendonUnits.
void expectUnitsAreSums(const Model& m, const Table& L, const Table& U, double tol) {
  const std::vector<MusculotendonUnit> units = musculotendonUnits(m);
  ASSERT_EQ(U.labels.size(), units.size());
  ASSERT_EQ(U.rows(), L.rows());
  for (size_t k = 0; k < units.size(); ++k) {
    EXPECT_EQ(U.labels[k], m.wires[units[k].muscle].name);
    for (int f = 0; f < L.rows(); ++f) {
      double sum = 0;
      for (int w : units[k].wires) sum += L.data(f, w);
      EXPECT_NEAR(U.data(f, k), sum, tol) << U.labels[k] << " frame " << f;
    }
  }
}

// arm_biceps: the elbow 0 -> 90 deg. Balanced, the biceps long head's unit shortens with the
// elbow; fixed, the long head's wire (ending at the frozen junction link) keeps its length, and
// the fixed output is the library's lengths at the default link poses.
TEST(CmdKinematics, BicepsUnitFollowsTheElbowWithBalancedLinks) {
  const std::string dir = test::tempDir("cmd_kin_biceps");
  const std::string model = modelPath("arm_biceps.xml");
  const std::string pose = writeSweep(dir + "/p.sto", "elbow.angle", 0, M_PI / 2, 7);
  kinematics(model, pose, dir + "/bal");
  kinematics(model, pose, dir + "/fix", "--virtual-links fixed");
  const Model m = loadModel(model);
  const Table Lb = readSto(dir + "/bal/lengths.sto"), Ub = readSto(dir + "/bal/units.sto");
  const Table Lf = readSto(dir + "/fix/lengths.sto"), Uf = readSto(dir + "/fix/units.sto");
  expectUnitsAreSums(m, Lb, Ub, 1e-12);
  expectUnitsAreSums(m, Lf, Uf, 1e-12);
  const int lh = column(Lb, "biceps_long_head"), ulh = column(Ub, "biceps_long_head");
  // Elbow flexion shortens the biceps: its unit by several cm, monotonically.
  const double d_unit = Ub.data(6, ulh) - Ub.data(0, ulh);
  EXPECT_LT(d_unit, -0.02) << d_unit;
  for (int f = 1; f < Ub.rows(); ++f) EXPECT_LT(Ub.data(f, ulh), Ub.data(f - 1, ulh)) << f;
  // Balanced, the junction link leaves its authored place (the wires' tones against the
  // anchor): the long head's wire is 0.55 mm shorter than with the link fixed at the default
  // pose, where it keeps its length at every elbow angle. Over 0-90 deg the balanced wire moves
  // < 0.1 mm: the tendon beyond the junction carries the elbow's motion, so the unit is the
  // length that follows the joint.
  EXPECT_GT(std::abs(Lb.data(0, lh) - Lf.data(0, lh)), 1e-4);
  for (int f = 1; f < Lf.rows(); ++f) EXPECT_NEAR(Lf.data(f, lh), Lf.data(0, lh), 1e-12);
  EXPECT_GT(std::abs(Ub.data(6, ulh) - Lb.data(6, lh)), 0.1);  // the tendons are in the unit

  // Fixed = the lengths of StateWireKinematics at the file's pose, links at their defaults.
  SomatoSystem system(m);
  const Table P = readSto(pose);
  const Eigen::MatrixXd q = poseCoordinatesFromTable(P, m, system.topology(), pose);
  StateWireKinematics kin(system);
  SimTK::State state = system.makeDefaultState();
  for (int f = 0; f < P.rows(); ++f) {
    system.setCoordinates(state, q.row(f).transpose());
    system.system().realize(state, SimTK::Stage::Position);
    kin.compute(state, false);
    for (int i = 0; i < int(Lf.labels.size()); ++i)
      EXPECT_EQ(Lf.data(f, i), kin.data().length_m[i]) << i;
  }
}

// Balanced lengths and lengthening speeds are those the analysis sees (Analysis::run with the
// physiological preset, the workspace's wire kinematics after each frame), on a synthetic
// motion of arm_biceps without filtering, with the analysis's generalized speeds.
TEST(CmdKinematics, BalancedLengthsAndSpeedsAreTheAnalysis) {
  const std::string dir = test::tempDir("cmd_kin_analysis");
  const std::string model = modelPath("arm_biceps.xml");
  SomatoSystem system(loadModel(model));
  const Topology& topo = system.topology();
  const SampledMotion motion = SyntheticMotion(system.model(), topo).sample(0.3, 100);
  AnalysisOptions o;
  o.filter.cutoff_Hz = 0;                                     // the poses as given
  o.distribution.preset = DistributionPreset::Physiological;  // wire speeds computed
  o.distribution.methods = {
      {"phys", DistributionFormulation::WeightedSquares, DistributionSolver::ActiveSet}};
  const Analysis analysis(system, o);
  const AnalysisInput input = analysis.prepare(motion.time_s, motion.coordinates, "synthetic");
  const int n = static_cast<int>(input.motion.time_s.size());
  const int nl = static_cast<int>(system.model().wires.size() + system.model().cartilages.size());
  Eigen::MatrixXd lengths(n, nl), speeds(n, nl);
  int frames = 0;
  analysis.run(input, [&](const FrameResult& r, const AnalysisWorkspace& ws) {
    lengths.row(r.status.frame) = ws.wireKinematics().data().length_m.transpose();
    speeds.row(r.status.frame) = ws.wireKinematics().data().lengthening_speed_m_per_s.transpose();
    ++frames;
  });
  ASSERT_EQ(frames, n);
  writeSto(
      makeTable("motion", topo.coordinate_names, input.motion.time_s, input.motion.coordinates),
      dir + "/q.sto");
  writeSto(makeTable("speeds", topo.dof_names, input.motion.time_s, input.motion.speeds),
           dir + "/u.sto");
  kinematics(model, dir + "/q.sto", dir + "/k", "--speeds " + dir + "/u.sto");
  const Table L = readSto(dir + "/k/lengths.sto"), V = readSto(dir + "/k/speeds.sto");
  ASSERT_EQ(L.rows(), n);
  ASSERT_EQ(int(L.labels.size()), nl);
  double worst_l = 0, worst_v = 0, moved = 0, fast = 0;
  for (int f = 0; f < n; ++f)
    for (int i = 0; i < nl; ++i) {
      worst_l = std::max(worst_l, std::abs(L.data(f, i) - lengths(f, i)));
      worst_v = std::max(worst_v, std::abs(V.data(f, i) - speeds(f, i)));
      moved = std::max(moved, std::abs(lengths(f, i) - lengths(0, i)));
      fast = std::max(fast, std::abs(speeds(f, i)));
    }
  EXPECT_GT(moved, 0.005);  // m: the motion moves the paths
  EXPECT_GT(fast, 0.01);    // m/s
  // Measured: 0 for both (the same solves from the same warm starts).
  EXPECT_LE(worst_l, 1e-9) << "max |l_kinematics - l_analysis| (m)";
  EXPECT_LE(worst_v, 1e-9) << "max |v_kinematics - v_analysis| (m/s)";
}

// unit_speeds.sto: the sums of the wires' speeds, and the central differences of units.sto along
// a smooth motion (motion synth at 1 kHz) with balanced links. The balanced pose is C1 but its
// speed turns sharply where a tendon goes slack (the path law's 0.1 mm blend): there a central
// difference over 2 ms is the mean speed over the stencil, not the speed at its centre. So:
// |fd - v| <= 1e-4 max|v| at >= 97 % of the samples (measured: 99 %, 24 of 2495 samples outside),
// and everywhere the difference lies within the speeds sampled over its stencil (a mean of a
// continuous v).
TEST(CmdKinematics, UnitSpeedsAreDerivativesOfUnitLengths) {
  const std::string dir = test::tempDir("cmd_kin_unit_speeds");
  const std::string model = modelPath("arm_biceps.xml");
  std::string log;
  ASSERT_EQ(run(bin() + " motion synth --model " + model + " --duration 0.5 --rate 1000 --out " +
                    dir + "/q.sto --speeds-out " + dir + "/u.sto",
                &log),
            0)
      << log;
  kinematics(model, dir + "/q.sto", dir + "/k", "--speeds " + dir + "/u.sto");
  const Model m = loadModel(model);
  const Table U = readSto(dir + "/k/units.sto"), V = readSto(dir + "/k/unit_speeds.sto");
  expectUnitsAreSums(m, readSto(dir + "/k/speeds.sto"), V, 1e-12);
  ASSERT_EQ(U.rows(), 501);
  const int nu = static_cast<int>(U.labels.size());
  double scale = 0;
  for (int f = 0; f < V.rows(); ++f)
    for (int k = 0; k < nu; ++k) scale = std::max(scale, std::abs(V.data(f, k)));
  ASSERT_GT(scale, 0.01);  // m/s
  const double tol = 1e-4 * scale;
  int close = 0, samples = 0;
  double outside = 0;
  for (int f = 1; f + 1 < U.rows(); ++f)
    for (int k = 0; k < nu; ++k) {
      const double fd = (U.data(f + 1, k) - U.data(f - 1, k)) / (U.time_s[f + 1] - U.time_s[f - 1]);
      close += std::abs(fd - V.data(f, k)) <= tol;
      ++samples;
      const double lo = std::min({V.data(f - 1, k), V.data(f, k), V.data(f + 1, k)});
      const double hi = std::max({V.data(f - 1, k), V.data(f, k), V.data(f + 1, k)});
      outside = std::max({outside, lo - fd, fd - hi});
    }
  EXPECT_GE(close, 0.97 * samples) << close << " of " << samples << " within " << tol << " m/s";
  EXPECT_LE(outside, tol) << "a central difference outside its stencil's speeds (m/s)";
}

// human53, right ankle: dorsiflexion (toes up) lengthens tibialis posterior's unit (a plantar
// flexor) and shortens extensor digitorum longus's (a dorsiflexor), while tibialis posterior's
// muscle wire, fibula to tibia, keeps its length: its tendon carries the ankle's motion.
TEST(CmdKinematics, Human53AnkleActionIsInTheUnits) {
  const std::string dir = test::tempDir("cmd_kin_ankle");
  const std::string model = modelPath("human53.xml");
  const std::string pose = writeSweep(dir + "/p.sto", "ankle_r.rz", -0.3, 0.3, 5);
  kinematics(model, pose, dir + "/k");
  const Table L = readSto(dir + "/k/lengths.sto"), U = readSto(dir + "/k/units.sto");
  const Table B = readSto(dir + "/k/bodies.sto");
  expectUnitsAreSums(loadModel(model), L, U, 1e-12);
  // Which way is dorsiflexion: the toes' origin (in front of the ankle) rises with it.
  const int toes_y = column(B, "toes_r.py");
  const double dorsi = B.data(4, toes_y) > B.data(0, toes_y) ? 1.0 : -1.0;
  EXPECT_GT(std::abs(B.data(4, toes_y) - B.data(0, toes_y)), 0.02);
  const int tp = column(U, "m_tibialis_posterior_r"),
            edl = column(U, "m_extensor_digitorum_longus_r");
  const double d_tp = dorsi * (U.data(4, tp) - U.data(0, tp));
  const double d_edl = dorsi * (U.data(4, edl) - U.data(0, edl));
  EXPECT_GT(d_tp, 0.005) << "tibialis posterior unit change with dorsiflexion (m)";
  EXPECT_LT(d_edl, -0.005) << "extensor digitorum longus unit change with dorsiflexion (m)";
  for (int f = 1; f < U.rows(); ++f) {
    EXPECT_GT(dorsi * (U.data(f, tp) - U.data(f - 1, tp)), 0) << f;
    EXPECT_LT(dorsi * (U.data(f, edl) - U.data(f - 1, edl)), 0) << f;
  }
  const int tp_wire = column(L, "m_tibialis_posterior_r");
  for (int f = 1; f < L.rows(); ++f) EXPECT_NEAR(L.data(f, tp_wire), L.data(0, tp_wire), 1e-12);
}

TEST(CmdKinematics, RejectsABadVirtualLinkMode) {
  const std::string dir = test::tempDir("cmd_kin_bad_mode");
  const std::string pose = writeSweep(dir + "/p.sto", "elbow.angle", 0, 1, 2);
  std::string log;
  EXPECT_EQ(run(bin() + " kinematics --model " + modelPath("arm_biceps.xml") + " --pose " + pose +
                    " --out " + dir + "/k --virtual-links loose",
                &log),
            2);
  EXPECT_NE(log.find("--virtual-links"), std::string::npos) << log;
  EXPECT_NE(log.find("loose"), std::string::npos) << log;
}

}  // namespace cmd_kinematics_test
}  // namespace somato
