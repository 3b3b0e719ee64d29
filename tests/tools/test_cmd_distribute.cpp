// Tests of tools/cmd_distribute.cpp: `somato distribute` on arm_biceps with a synthetic
// motion: files, the reported metrics recomputed from the written tensions, bad inputs.
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/kinematics.h>

#include <gtest/gtest.h>

#include "json_reader.h"
#include "test_support.h"

#include <string>
#include <utility>
#include <vector>

namespace somato {
namespace cmd_distribute_test {

std::string bin() { return test::somatoBinary(); }
std::string arm() { return test::modelPath("arm_biceps.xml"); }

TEST(CmdDistribute, CompareWritesBothAndMetricsAreConsistent) {
  const std::string dir = test::tempDir("cmd_distribute");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + arm() + " --out " + dir +
                          "/q.sto --duration 0.5 --rate 100",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --compare --out " + dir + "/d",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("ratio LP/QP"), std::string::npos) << out;
  ASSERT_EQ(test::run(bin() + " inverse-dynamics --model " + arm() + " --motion " + dir +
                          "/q.sto --out " + dir + "/id",
                      &out),
            0)
      << out;
  const Table q = readSto(dir + "/id/motion.sto"), tau = readSto(dir + "/d/tau.sto");
  const std::string summary = test::readFile(dir + "/d/summary.txt");
  EXPECT_NE(summary.find("solved by both: 51"), std::string::npos) << summary;
  SomatoSystem sys(loadModel(arm()));
  StateWireKinematics kin(sys);
  SimTK::State s = sys.makeDefaultState();
  for (const std::string m : {"lp", "qp"}) {
    const Table T = readSto(dir + "/d/tensions_" + m + ".sto"),
                M = readSto(dir + "/d/metrics_" + m + ".sto");
    ASSERT_EQ(T.rows(), 51);
    ASSERT_EQ(static_cast<int>(T.labels.size()), kin.paths().size());
    EXPECT_EQ(M.data.col(M.findColumn("status")).cwiseAbs().maxCoeff(), 0.0) << m;
    EXPECT_GE(T.data.minCoeff(), -1e-9) << m;  // wires only pull
    for (int f : {0, 25, 50}) {
      sys.setCoordinates(s, q.data.row(f).transpose());
      sys.system().realize(s, SimTK::Stage::Position);
      kin.compute(s, false);
      const Eigen::VectorXd r =
          tau.data.row(f).transpose() + kin.data().J.transpose() * T.data.row(f).transpose();
      EXPECT_NEAR(M.data(f, M.findColumn("torque_residual_sq")), r.squaredNorm(),
                  1e-8 * (1 + r.squaredNorm()))
          << m << f;
      EXPECT_NEAR(M.data(f, M.findColumn("tension_deviation_sq")), T.data.row(f).squaredNorm(),
                  1e-8 * (1 + T.data.row(f).squaredNorm()))
          << m << f;
      EXPECT_GT(T.data.row(f).maxCoeff(), 1.0) << m << f;  // the arm is held against gravity
    }
  }
  const Table C = readSto(dir + "/d/compare.sto");
  EXPECT_GE(C.findColumn("lp_time_s"), 0);
  EXPECT_GE(C.findColumn("qp_torque_residual_sq"), 0);
  // Single method: tensions.sto and metrics.sto; a larger w_QP lowers the torque residual.
  ASSERT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --method qp --w-qp 1e2 --out " + dir + "/lo",
                      &out),
            0)
      << out;
  const Table Mlo = readSto(dir + "/lo/metrics.sto"), Mhi = readSto(dir + "/d/metrics_qp.sto");
  const int c = Mlo.findColumn("torque_residual_sq");
  EXPECT_GT(Mlo.data.col(c).sum(), Mhi.data.col(c).sum());
  // ... and a summary.txt of its own: frames solved and the mean residual of metrics.sto.
  const std::string s1 = test::readFile(dir + "/lo/summary.txt");
  EXPECT_NE(s1.find("qp (relaxed-qp"), std::string::npos) << s1;
  EXPECT_NE(s1.find("solved 51, failed 0"), std::string::npos) << s1;
  const std::string key = "||tau - J^T f||^2: mean ";
  const size_t at = s1.find(key);
  ASSERT_NE(at, std::string::npos) << s1;
  const double mean = std::stod(s1.substr(at + key.size()));
  EXPECT_NEAR(mean, Mlo.data.col(c).mean(), 1e-5 * Mlo.data.col(c).mean()) << s1;
}

TEST(CmdDistribute, PhysiologicalPresetIsTheDefault) {
  const std::string dir = test::tempDir("cmd_distribute_phys");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + arm() + " --out " + dir +
                          "/q.sto --duration 0.3 --rate 100",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --out " + dir + "/d",
                      &out),
            0)
      << out;
  const Table T = readSto(dir + "/d/tensions.sto"), M = readSto(dir + "/d/metrics.sto"),
              R = readSto(dir + "/d/reserves.sto"), P = readSto(dir + "/d/pose.sto"),
              tau = readSto(dir + "/d/tau.sto");
  ASSERT_EQ(T.rows(), 31);
  ASSERT_EQ(P.rows(), 31);
  SomatoSystem sys(loadModel(arm()));
  const Model& model = sys.model();
  EXPECT_EQ(static_cast<int>(P.labels.size()), sys.topology().ncoord);
  EXPECT_EQ(M.data.col(M.findColumn("status")).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LE(M.data.col(M.findColumn("max_activation")).maxCoeff(), 1 + 1e-9);
  EXPECT_LE(M.data.col(M.findColumn("balance_rel")).maxCoeff(), 1e-8);
  // Muscles within F_max in the file, and the reserves = tau + J^T T recomputed from the
  // written pose and tensions on every distributed (here: every skeletal) DOF.
  for (std::size_t i = 0; i < model.wires.size(); ++i)
    if (model.wires[i].kind == WireKind::Muscle) {
      EXPECT_LE(T.data.col(i).maxCoeff(), *model.wires[i].max_isometric_force_N * (1 + 1e-9));
    }
  StateWireKinematics kin(sys);
  SimTK::State s = sys.makeDefaultState();
  for (int f : {0, 15, 30}) {
    sys.setCoordinates(s, P.data.row(f).transpose());
    sys.system().realize(s, SimTK::Stage::Position);
    kin.compute(s, false);
    const Eigen::VectorXd r =
        tau.data.row(f).transpose() + kin.data().J.transpose() * T.data.row(f).transpose();
    for (std::size_t c = 0; c < R.labels.size(); ++c) {
      const int j = sys.topology().findDof(R.labels[c]);
      ASSERT_GE(j, 0) << R.labels[c];
      EXPECT_NEAR(R.data(f, c), r[j], 1e-6 * (1 + tau.data.row(f).norm())) << R.labels[c];
    }
  }
  const std::string summary = test::readFile(dir + "/d/summary.txt");
  EXPECT_NE(summary.find("muscles above F_max: 0"), std::string::npos) << summary;
  EXPECT_NE(summary.find("reserves: RMS"), std::string::npos) << summary;
  // The paper's options belong to the paper preset.
  EXPECT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --preset physiological --method lp --out " + dir + "/x",
                      &out),
            2);
  EXPECT_NE(out.find("--preset paper"), std::string::npos) << out;
  EXPECT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --preset paper --reserve-torque 2 --out " + dir + "/x",
                      &out),
            2);
}

TEST(CmdDistribute, ForceLengthVelocityWritesCapacitiesThatBoundTheMuscles) {
  const std::string dir = test::tempDir("cmd_distribute_flv");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + arm() + " --out " + dir +
                          "/q.sto --duration 0.3 --rate 100",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --force-length-velocity --out " + dir + "/d",
                      &out),
            0)
      << out;
  const Table T = readSto(dir + "/d/tensions.sto"), C = readSto(dir + "/d/capacity.sto");
  const Model model = loadModel(arm());
  int muscles = 0;
  for (std::size_t i = 0; i < model.wires.size(); ++i) {
    if (model.wires[i].kind != WireKind::Muscle) continue;
    ++muscles;
    const int c = C.findColumn(model.wires[i].name);
    ASSERT_GE(c, 0) << model.wires[i].name;
    const double fmax = *model.wires[i].max_isometric_force_N;
    for (Eigen::Index f = 0; f < C.rows(); ++f) {
      EXPECT_GT(C.data(f, c), 0.01 * fmax * (1 - 1e-12));
      EXPECT_LE(C.data(f, c), 1.8 * fmax);  // the eccentric plateau at most
      EXPECT_LE(T.data(f, i), C.data(f, c) * (1 + 1e-9)) << model.wires[i].name;
    }
  }
  EXPECT_EQ(static_cast<int>(C.labels.size()), muscles);
  const std::string summary = test::readFile(dir + "/d/summary.txt");
  EXPECT_NE(summary.find("muscles above F_max fl fv cos(alpha): 0"), std::string::npos) << summary;
  EXPECT_NE(summary.find("force-length-velocity: " + std::to_string(muscles) + " muscles"),
            std::string::npos)
      << summary;
  EXPECT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --method qp --force-length-velocity --out " + dir + "/x",
                      &out),
            2);
  EXPECT_NE(out.find("physiological preset"), std::string::npos) << out;
}

// The paper's exact forms (eq. 11-13) leave arm_biceps's 17 torque equations unmet by its 8
// paths in every frame: the summaries say so instead of printing means over no frame (NaN).
TEST(CmdDistribute, SummariesOfNoSolvedFrameSaySoWithoutNan) {
  const std::string dir = test::tempDir("cmd_distribute_none");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + arm() + " --out " + dir +
                          "/q.sto --duration 0.05 --rate 100",
                      &out),
            0)
      << out;
  EXPECT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --method both --exact --out " + dir + "/d",
                      &out),
            1)
      << out;
  const std::string summary = test::readFile(dir + "/d/summary.txt");
  for (const std::string& text : {out, summary}) {
    EXPECT_NE(text.find("frames: 6, solved by both: 0\nno frame solved by both"), std::string::npos)
        << text;
    EXPECT_NE(text.find("lp (exact-lp / glpk): solved 0, failed 6\n  no frame solved"),
              std::string::npos)
        << text;
    EXPECT_NE(text.find("): solved 0, failed 6\n  no frame solved: no means\n"), std::string::npos)
        << text;
    EXPECT_EQ(text.find("nan"), std::string::npos) << text;
    EXPECT_EQ(text.find("mean time per frame"), std::string::npos) << text;
  }
  // summary.json parses; with nothing solved its peaks and means are null
  const test::JsonValue j = test::parseJson(test::readFile(dir + "/d/summary.json"));
  ASSERT_EQ(j.at("methods").array.size(), 2u);
  for (const test::JsonValue& m : j.at("methods").array) {
    EXPECT_EQ(m.at("frames_solved").number, 0);
    const test::JsonValue& q = m.at("quantities").at("muscle_tension");
    EXPECT_EQ(q.at("mean_abs").type, test::JsonValue::Type::Null);
    EXPECT_EQ(q.at("peak").at("value").type, test::JsonValue::Type::Null);
    EXPECT_EQ(q.at("peak").at("frame").type, test::JsonValue::Type::Null);
  }
}

TEST(CmdDistribute, OutputsFilesAndSummaryJsonAgree) {
  const std::string dir = test::tempDir("cmd_distribute_outputs");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + arm() + " --out " + dir +
                          "/q.sto --duration 0.3 --rate 100",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --csv --out " + dir + "/d",
                      &out),
            0)
      << out;
  const Model model = loadModel(arm());
  const Table T = readSto(dir + "/d/tensions.sto"), mt = readSto(dir + "/d/muscle_lengths.sto");
  const Table jr = readSto(dir + "/d/joint_reactions.sto"),
              jc = readSto(dir + "/d/joint_contact.sto");
  const Table bone = readSto(dir + "/d/bone_stress.sto"),
              frac = readSto(dir + "/d/muscle_force_fraction.sto");
  ASSERT_EQ(T.rows(), 31);
  EXPECT_EQ(mt.labels.size(), 5u);  // one unit per muscle wire
  EXPECT_EQ(jr.labels.size(), 12 * model.joints.size());
  EXPECT_EQ(jr.labels[0], "shoulder_fx_child");
  EXPECT_EQ(jc.labels.size(), 4 * model.joints.size());
  EXPECT_EQ(bone.labels.size(), 11u * 3);  // humerus, ulna, radius mid-shafts
  EXPECT_EQ(bone.labels[0], "humerus_mid_axial_N");
  EXPECT_TRUE(jr.data.allFinite());
  EXPECT_TRUE(bone.data.allFinite());
  // T / F_max from the tensions
  const int bra = T.findColumn("brachialis"), bra_frac = frac.findColumn("brachialis");
  ASSERT_GE(bra, 0);
  ASSERT_GE(bra_frac, 0);
  for (int f = 0; f < T.rows(); ++f)
    EXPECT_NEAR(frac.data(f, bra_frac), T.data(f, bra) / 987.3, 1e-12);
  // the CSV holds the same numbers
  const std::string csv = test::readFile(dir + "/d/joint_reactions.csv");
  EXPECT_EQ(csv.rfind("time,shoulder_fx_child,", 0), 0u) << csv.substr(0, 80);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 32);
  // summary.json: valid, its peaks are those of the files
  const test::JsonValue j = test::parseJson(test::readFile(dir + "/d/summary.json"));
  EXPECT_EQ(j.at("frames").number, 31);
  const test::JsonValue& sections = j.at("bone_sections");
  ASSERT_EQ(sections.array.size(), 3u);
  const test::JsonValue& humerus = sections.array[0];
  EXPECT_EQ(humerus.at("body").string, "humerus");
  const double a = humerus.at("outer_a_m").number, b = humerus.at("outer_b_m").number,
               t = humerus.at("cortical_m").number;
  EXPECT_NEAR(humerus.at("area_m2").number, 3.14159265358979 * (a * b - (a - t) * (b - t)), 1e-12);
  const test::JsonValue& m = j.at("methods").array.at(0);
  EXPECT_EQ(m.at("frames_solved").number, 31);
  const test::JsonValue& tension = m.at("quantities").at("muscle_tension");
  double peak = 0;
  std::string peak_col;
  int peak_frame = -1;
  for (std::size_t c = 0; c < T.labels.size(); ++c) {
    if (model.wires[c].kind != WireKind::Muscle) continue;
    for (int f = 0; f < T.rows(); ++f)
      if (std::abs(T.data(f, c)) > peak) {
        peak = std::abs(T.data(f, c));
        peak_col = T.labels[c];
        peak_frame = f;
      }
  }
  EXPECT_EQ(tension.at("peak").at("column").string, peak_col);
  EXPECT_NEAR(tension.at("peak").at("value").number, peak, 1e-6 * peak);
  EXPECT_EQ(tension.at("peak").at("frame").number, peak_frame);
  EXPECT_NEAR(tension.at("peak").at("time_s").number, T.time_s[peak_frame], 1e-12);
  EXPECT_EQ(tension.at("largest").array.size(), 5u);
  const test::JsonValue& contact = m.at("quantities").at("joint_contact_force");
  double cpeak = 0;
  for (std::size_t c = 3; c < jc.labels.size(); c += 4)
    cpeak = std::max(cpeak, jc.data.col(c).maxCoeff());
  EXPECT_NEAR(contact.at("peak").at("value").number, cpeak, 1e-6 * cpeak);
  EXPECT_NEAR(contact.at("peak").at("body_weights").number * m.at("body_weight_N").number, cpeak,
              1e-6 * cpeak);
  // reserves: the worst DOF's RMS from reserves.sto
  const Table res = readSto(dir + "/d/reserves.sto");
  double worst = 0;
  for (Eigen::Index c = 0; c < res.data.cols(); ++c)
    worst = std::max(worst, std::sqrt(res.data.col(c).squaredNorm() / res.rows()));
  ASSERT_GE(m.at("reserves").array.size(), 1u);
  EXPECT_NEAR(m.at("reserves").array[0].at("rms").number, worst, 1e-6 * (worst + 1e-12));
  // the residual DOFs of residuals.sto (none here: the shoulder ball on ground is no free root)
  EXPECT_EQ(m.at("residuals").array.size(), readSto(dir + "/d/residuals.sto").labels.size());
}

TEST(CmdDistribute, BadInputs) {
  const std::string dir = test::tempDir("cmd_distribute_bad");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + arm() + " --out " + dir +
                          "/q.sto --duration 0.2 --rate 100",
                      &out),
            0);
  EXPECT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --method simplex --out " + dir + "/x",
                      &out),
            2);
  EXPECT_NE(out.find("--method"), std::string::npos) << out;
  EXPECT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/q.sto --method qp --qp-solver glpk --out " + dir + "/x",
                      &out),
            2);
  EXPECT_NE(out.find("glpk"), std::string::npos) << out;
  EXPECT_NE(test::run(bin() + " distribute --model " + arm() + " --motion " + dir +
                          "/none.sto --out " + dir + "/x",
                      &out),
            0);
  EXPECT_NE(out.find("none.sto"), std::string::npos) << out;
  // A treadmill belt's velocity: with --grf predict, three numbers, in the floor's plane.
  for (const auto& [option, message] : std::vector<std::pair<std::string, std::string>>{
           {"--floor-velocity -1,0,0", "needs --grf predict"},
           {"--grf predict --floor-velocity -1,0", "expected x,y,z in m/s"},
           {"--grf predict --floor-velocity -1,0.5,0", "floor's plane"}}) {
    EXPECT_EQ(test::run(bin() + " distribute --model " + arm() + " --motion " + dir + "/q.sto " +
                            option + " --out " + dir + "/x",
                        &out),
              2)
        << option;
    EXPECT_NE(out.find(message), std::string::npos) << option << ": " << out;
  }
}

}  // namespace cmd_distribute_test
}  // namespace somato
