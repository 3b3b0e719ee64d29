// Tests of plugin/analysis.cpp: the analysis pipeline object against the command-line
// program that calls it (files written by `somato distribute` / `inverse-dynamics`), the
// per-frame entry against the whole-motion run, status codes and messages of failing frames,
// the residual-row rule, one Analysis shared by two threads.
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/synthetic_motion.h>
#include <somato/plugin/analysis/analysis.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>
#include <thread>

namespace somato {
namespace analysis_test {

std::string arm() { return test::modelPath("arm_biceps.xml"); }

/// The synthetic motion of `system` (duration_s at 100 Hz) written as the pose table
/// `somato motion synth` writes.
std::string writeSynth(const SomatoSystem& system, const std::string& dir, double duration_s) {
  const SampledMotion m =
      SyntheticMotion(system.model(), system.topology()).sample(duration_s, 100);
  const std::string path = dir + "/q.sto";
  writeSto(
      makeTable("synthetic motion", system.topology().coordinate_names, m.time_s, m.coordinates),
      path);
  return path;
}

AnalysisOptions qpOptions() {
  AnalysisOptions o;
  o.distribution.preset = DistributionPreset::Paper;
  o.distribution.methods = {
      {"qp", DistributionFormulation::RelaxedQP, DistributionSolver::ActiveSet}};
  return o;
}

double maxRelDiff(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  EXPECT_EQ(a.rows(), b.rows());
  EXPECT_EQ(a.cols(), b.cols());
  if (a.rows() != b.rows() || a.cols() != b.cols()) return INFINITY;
  return ((a - b).cwiseAbs().array() / (1 + a.cwiseAbs().array())).maxCoeff();
}

TEST(Analysis, ReproducesTheCommandsFiles) {
  const std::string dir = test::tempDir("analysis_cli");
  SomatoSystem system(loadModel(arm()));
  const std::string q = writeSynth(system, dir, 0.5);
  std::string out;
  ASSERT_EQ(test::run(test::somatoBinary() + " distribute --model " + arm() + " --motion " + q +
                          " --method both --out " + dir + "/d",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(test::somatoBinary() + " inverse-dynamics --model " + arm() + " --motion " +
                          q + " --out " + dir + "/id",
                      &out),
            0)
      << out;
  AnalysisOptions o;
  o.distribution.preset = DistributionPreset::Paper;
  o.distribution.methods = {
      {"lp", DistributionFormulation::RelaxedLP, DistributionSolver::Glpk},
      {"qp", DistributionFormulation::RelaxedQP, DistributionSolver::ActiveSet}};
  const Analysis analysis(system, o);
  const AnalysisResult r = analysis.run(q);
  ASSERT_EQ(r.motion.time_s.size(), 51);
  EXPECT_EQ(r.failedFrames(), 0);
  EXPECT_EQ(maxRelDiff(r.tau_G, readSto(dir + "/d/tau.sto").data), 0.0);
  EXPECT_EQ(maxRelDiff(r.motion.coordinates, readSto(dir + "/id/motion.sto").data), 0.0);
  EXPECT_EQ(maxRelDiff(r.motion.speeds, readSto(dir + "/id/speeds.sto").data), 0.0);
  ASSERT_EQ(r.distributions.size(), 2u);
  for (const DistributionRun& d : r.distributions) {
    EXPECT_EQ(d.failedFrames(), 0) << d.method.tag;
    EXPECT_EQ(maxRelDiff(d.tension_N, readSto(dir + "/d/tensions_" + d.method.tag + ".sto").data),
              0.0);
    const Table M = readSto(dir + "/d/metrics_" + d.method.tag + ".sto");
    EXPECT_EQ(M.labels, distributionMetricLabels());
    const int t = M.findColumn("time_s");  // wall time differs run to run
    Eigen::MatrixXd a = d.metrics, b = M.data;
    a.col(t).setZero();
    b.col(t).setZero();
    EXPECT_EQ(maxRelDiff(a, b), 0.0) << d.method.tag;
    EXPECT_GT(d.tension_N.maxCoeff(), 1.0);  // the arm is held against gravity
  }
}

TEST(Analysis, SyntheticMotionIsTheCommands) {
  const std::string dir = test::tempDir("analysis_synth");
  std::string out;
  ASSERT_EQ(test::run(test::somatoBinary() + " motion synth --model " + arm() +
                          " --duration 0.3 --rate 50 --out " + dir + "/q.sto --speeds-out " + dir +
                          "/u.sto",
                      &out),
            0)
      << out;
  SomatoSystem system(loadModel(arm()));
  const SampledMotion m = SyntheticMotion(system.model(), system.topology()).sample(0.3, 50);
  ASSERT_EQ(m.time_s.size(), 16);
  EXPECT_EQ(maxRelDiff(m.coordinates, readSto(dir + "/q.sto").data), 0.0);
  EXPECT_EQ(maxRelDiff(m.speeds, readSto(dir + "/u.sto").data), 0.0);
}

TEST(Analysis, FrameByFrameEqualsRunAndTheCallbackSeesEveryFrame) {
  const std::string dir = test::tempDir("analysis_frames");
  SomatoSystem system(loadModel(arm()));
  const Analysis analysis(system, qpOptions());
  const AnalysisInput input = analysis.prepare(writeSynth(system, dir, 0.2));
  int calls = 0;
  const AnalysisResult r =
      analysis.run(input, [&](const FrameResult& f, const AnalysisWorkspace& ws) {
        EXPECT_EQ(f.status.frame, calls);
        EXPECT_DOUBLE_EQ(ws.state().getTime(), input.motion.time_s[calls]);
        ++calls;
      });
  ASSERT_EQ(calls, input.motion.time_s.size());
  // The same frames through analyzeFrame with one workspace (a real-time front end).
  AnalysisWorkspace ws(analysis);
  FrameInput in;
  FrameResult out;
  for (int f = 0; f < calls; ++f) {
    in.index = f;
    in.time_s = input.motion.time_s[f];
    in.q = input.motion.coordinates.row(f).transpose();
    in.u = input.motion.speeds.row(f).transpose();
    in.udot = input.motion.accelerations.row(f).transpose();
    analysis.analyzeFrame(ws, in, out);
    ASSERT_TRUE(out.status.ok()) << out.status.str();
    EXPECT_EQ((out.tau_G - r.tau_G.row(f).transpose()).cwiseAbs().maxCoeff(), 0.0) << f;
    EXPECT_EQ((out.distribution[0].tension_N - r.distributions[0].tension_N.row(f).transpose())
                  .cwiseAbs()
                  .maxCoeff(),
              0.0)
        << f;
  }
  // Wrong sizes are the caller's error.
  in.q.resize(2);
  EXPECT_THROW(analysis.analyzeFrame(ws, in, out), std::invalid_argument);
}

TEST(Analysis, FailingFramesHaveACodeAndAMessageNamingTheFrame) {
  const std::string dir = test::tempDir("analysis_fail");
  SomatoSystem system(loadModel(arm()));
  const Analysis analysis(system, qpOptions());
  const AnalysisInput input = analysis.prepare(writeSynth(system, dir, 0.1));
  AnalysisWorkspace ws(analysis);
  FrameInput in;
  in.index = 3;
  in.time_s = 0.03;
  in.q = input.motion.coordinates.row(3).transpose();
  in.u = input.motion.speeds.row(3).transpose();
  in.udot = input.motion.accelerations.row(3).transpose();
  FrameResult out;
  // A load on a virtual link: inverse dynamics throws, the frame fails before the distribution.
  SourceLoad bad;
  bad.link = analysis.system().topology().findLink("vl_biceps_junction");
  ASSERT_GE(bad.link, 0);
  in.loads = {bad};
  analysis.analyzeFrame(ws, in, out);
  EXPECT_EQ(out.status.code, StatusCode::InverseDynamicsFailed);
  EXPECT_FALSE(out.status.ok());
  EXPECT_EQ(out.status.str().rfind("frame 3 (time 0.03 s): ", 0), 0u) << out.status.str();
  EXPECT_TRUE(out.tau_G.array().isNaN().all());
  ASSERT_EQ(out.distribution_status.size(), 1u);
  EXPECT_EQ(out.distribution_status[0].code, StatusCode::InverseDynamicsFailed);
  EXPECT_EQ(static_cast<int>(out.distribution_status[0].code), 6);
  EXPECT_EQ(out.distribution_status[0].message, "inverse dynamics failed: " + out.status.message);
  // NaN accelerations: tau_G is NaN, the distribution rejects it (InvalidInput, code 3).
  in.loads.clear();
  in.udot.setConstant(NAN);
  analysis.analyzeFrame(ws, in, out);
  EXPECT_TRUE(out.status.ok()) << out.status.str();
  EXPECT_EQ(out.distribution_status[0].code, StatusCode::InvalidInput);
  EXPECT_EQ(static_cast<int>(out.distribution_status[0].code), 3);
  EXPECT_EQ(out.distribution_status[0].message.rfind("invalid-input", 0), 0u)
      << out.distribution_status[0].message;
  // Over a whole run the metrics' status column carries the code.
  AnalysisInput broken = input;
  broken.loads = {bad};
  broken.load_values = {Eigen::MatrixXd::Zero(input.motion.time_s.size(), 9)};
  broken.load_labels = {"vl_biceps_junction"};
  const AnalysisResult r = analysis.run(broken);
  EXPECT_EQ(r.failedFrames(), r.motion.time_s.size());
  EXPECT_EQ(r.distributions[0].failedFrames(), r.motion.time_s.size());
  EXPECT_TRUE((r.distributions[0].metrics.col(0).array() == 6).all());
  EXPECT_TRUE(r.distributions[0].tension_N.array().isNaN().all());
  EXPECT_EQ(r.status[4].str().rfind("frame 4 (time 0.04 s): ", 0), 0u) << r.status[4].str();
}

TEST(Analysis, ResidualRowsAreNotAskedOfTheWires) {
  SomatoSystem system(loadModel(test::modelPath("human53.xml")));
  const Topology& topo = system.topology();
  const Analysis analysis(system, qpOptions());
  // Six residual rows per skeletal free joint of human53 (the root first).
  const std::vector<int>& res = analysis.residualDofs();
  ASSERT_FALSE(res.empty());
  ASSERT_EQ(res.size() % 6, 0u);
  for (int d : res) {
    EXPECT_EQ(topo.links[topo.dof_link[d]].type, JointType::Free);
    EXPECT_FALSE(topo.links[topo.dof_link[d]].is_virtual);
  }
  for (int d = 0; d < topo.ndof; ++d)
    EXPECT_EQ(analysis.problem().a_tau[d],
              std::find(res.begin(), res.end(), d) == res.end() ? 1.0 : 0.0)
        << d;
  // One frame: the reported torque residual is that of tau_G with those rows zeroed.
  const SampledMotion m = SyntheticMotion(system.model(), topo).sample(0.04, 100);
  const AnalysisInput input = analysis.prepare(m.time_s, m.coordinates, "synthetic");
  AnalysisWorkspace ws(analysis);
  FrameInput in;
  in.index = 2;
  in.time_s = input.motion.time_s[2];
  in.q = input.motion.coordinates.row(2).transpose();
  in.u = input.motion.speeds.row(2).transpose();
  in.udot = input.motion.accelerations.row(2).transpose();
  FrameResult out;
  analysis.analyzeFrame(ws, in, out);
  ASSERT_EQ(out.distribution_status[0].code, StatusCode::Ok) << out.distribution_status[0].message;
  Eigen::VectorXd tau_w = out.tau_G;
  for (int d : res) tau_w[d] = 0;
  const Eigen::VectorXd r =
      tau_w + ws.wireKinematics().data().J.transpose() * out.distribution[0].tension_N;
  EXPECT_NEAR(out.distribution[0].torque_residual_sq, r.squaredNorm(),
              1e-8 * (1 + r.squaredNorm()));
  EXPECT_GT(out.tau_G.segment(res[0], 6).norm(), 1.0);  // the root carries the body's weight
  // The other rule: every row is distributed.
  AnalysisOptions all = qpOptions();
  all.residual_rows = ResidualRows::None;
  const Analysis none(system, all);
  EXPECT_TRUE(none.residualDofs().empty());
  EXPECT_EQ(none.problem().a_tau, Eigen::VectorXd::Ones(topo.ndof));
}

TEST(Analysis, OneAnalysisServesTwoThreads) {
  const std::string dir = test::tempDir("analysis_threads");
  SomatoSystem system(loadModel(arm()));
  const Analysis analysis(system, qpOptions());
  const AnalysisInput input = analysis.prepare(writeSynth(system, dir, 0.2));
  AnalysisResult a, b;
  std::thread t1([&] { a = analysis.run(input); });
  std::thread t2([&] { b = analysis.run(input); });
  t1.join();
  t2.join();
  EXPECT_EQ((a.tau_G - b.tau_G).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((a.distributions[0].tension_N - b.distributions[0].tension_N).cwiseAbs().maxCoeff(),
            0.0);
}

TEST(Analysis, BadOptionsAndInputsAreReported) {
  SomatoSystem system(loadModel(arm()));
  AnalysisOptions o;
  o.distribution.methods = {{"x", DistributionFormulation::RelaxedQP, DistributionSolver::Glpk}};
  EXPECT_THROW(Analysis(system, o), std::invalid_argument);
  AnalysisOptions l;
  l.loads.somato_table_path = "/nonexistent/loads.sto";
  const Analysis analysis(system, l);
  const SampledMotion m = SyntheticMotion(system.model(), system.topology()).sample(0.1, 100);
  EXPECT_ANY_THROW(analysis.prepare(m.time_s, m.coordinates, "synthetic"));
  test::expectInputError(
      [&] { analysis.prepare(m.time_s.head(3), m.coordinates.topRows(3), "short.sto"); },
      {"short.sto"});
}

}  // namespace analysis_test
}  // namespace somato
