// Tests of tests/integration/kick_motion.h, the kick frames of the force-distribution benchmarks:
// they are the frames `somato motion retarget` + `somato distribute` make and solve. A short
// window of the CMU 10_01 kick (BVH in ../shared/data; skipped without it, failed with
// CI=true) goes through the command-line program in the test's temp dir, and the header's
// library calls on the same window must give the same pose table, the same tau_G (tau.sto)
// and, solving its frames in order with the same solvers, the same tensions and statuses.
// On those frames the active set also reaches Ipopt's relaxed-QP optimum.
#include "kick_motion.h"

#include <somato/core/io/table.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace somato {
namespace distribution_kick_test {

// 4.95-5.025 s of the BVH (120 Hz): 10 frames (54-63 of the benchmarks' 109) where the
// kick asks the largest joint torques; LP frame 57 is among them.
constexpr double kStart_s = 4.95, kEnd_s = 5.025;

double maxAbs(const Eigen::VectorXd& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; }

std::string kickMap() { return test::sourceDir() + "/models/retarget/cmu.map.tsv"; }

/// The header's frames of the window, built once for both tests.
test::RetargetedFrames& kickWindow() {
  static test::RetargetedFrames m = test::makeRetargetedFrames(
      test::modelPath("human53.xml"), test::kickBvhPath(), kickMap(), kStart_s, kEnd_s);
  return m;
}

TEST(DistributionKick, FramesEqualTheCommandsOutput) {
  SOMATO_REQUIRE_KICK();
  const std::string bvh = test::kickBvhPath();
  const std::string model = test::modelPath("human53.xml");
  const std::string map = kickMap();
  const std::string dir = test::tempDir("fd_kick");
  const std::string bin = test::somatoBinary();
  std::string out;
  ASSERT_EQ(test::run(bin + " motion retarget --bvh " + bvh + " --map " + map + " --model " +
                          model + " --start " + std::to_string(kStart_s) + " --end " +
                          std::to_string(kEnd_s) + " --out " + dir + "/q.sto",
                      &out),
            0)
      << out;
  // Exit status 1 when a frame fails (its row is then marked): compared below as well.
  const int rc = test::run(bin + " distribute --model " + model + " --motion " + dir +
                               "/q.sto --compare --out " + dir + "/d",
                           &out);
  ASSERT_TRUE(rc == 0 || rc == 1) << out;

  test::RetargetedFrames& m = kickWindow();
  ASSERT_GE(m.frames(), 8);
  ASSERT_EQ(m.J[0].rows(), m.nl());
  ASSERT_EQ(m.J[0].cols(), m.ng());

  // The pose table the command wrote, read as `somato distribute` reads it.
  const Table q = readSto(dir + "/q.sto");
  const Eigen::MatrixXd qc =
      poseCoordinatesFromTable(q, m.system->model(), m.system->topology(), dir + "/q.sto");
  ASSERT_EQ(qc.rows(), m.retargeted.rows());
  ASSERT_EQ(qc.cols(), m.retargeted.cols());
  EXPECT_EQ((qc - m.retargeted).cwiseAbs().maxCoeff(), 0.0);  // 17 digits: lossless

  // tau_G per frame: tau.sto.
  const Table tau = readSto(dir + "/d/tau.sto");
  ASSERT_EQ(tau.rows(), m.frames());
  ASSERT_EQ(static_cast<int>(tau.labels.size()), m.ng());
  for (int f = 0; f < m.frames(); ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    EXPECT_NEAR(tau.time_s[f], m.motion.time_s[f], 1e-12);
    EXPECT_TRUE(m.vl_pose[f].ok()) << m.vl_pose[f].status.message;
    const Eigen::VectorXd d = tau.data.row(f).transpose() - m.tau_G[f];
    EXPECT_LE(maxAbs(d), 1e-12 * (1 + maxAbs(m.tau_G[f])));
    // The kick asks real torques of the wires, and the free-joint rows are residuals.
    EXPECT_GT(maxAbs(m.tau[f]), 10.0);
    for (int dof : m.free_dofs) EXPECT_EQ(m.tau[f][dof], 0.0);
  }

  // Tensions and statuses of both runs: the same solvers in the same frame order.
  struct Run {
    const char* tag;
    DistributionFormulation f;
    DistributionSolver s;
  };
  for (const Run& r :
       {Run{"lp", DistributionFormulation::RelaxedLP, DistributionSolver::Glpk},
        Run{"qp", DistributionFormulation::RelaxedQP, DistributionSolver::ActiveSet}}) {
    SCOPED_TRACE(r.tag);
    const Table T = readSto(dir + "/d/tensions_" + std::string(r.tag) + ".sto");
    const Table M = readSto(dir + "/d/metrics_" + std::string(r.tag) + ".sto");
    ASSERT_EQ(T.rows(), m.frames());
    ASSERT_EQ(T.labels, m.problem.names);
    const int status = M.findColumn("status"), residual = M.findColumn("torque_residual_sq");
    ForceDistributor fd(m.problem, r.f, r.s);
    for (int f = 0; f < m.frames(); ++f) {
      SCOPED_TRACE("frame " + std::to_string(f));
      const DistributionResult& a = fd.solve(m.J[f], m.tau[f], m.frame[f]);
      EXPECT_EQ(static_cast<double>(a.status.code), M.data(f, status)) << a.status.message;
      if (a.status.code != StatusCode::Ok) continue;
      const Eigen::VectorXd d = T.data.row(f).transpose() - a.tension_N;
      EXPECT_LE(maxAbs(d), 1e-9 * (1 + maxAbs(a.tension_N)));
      EXPECT_NEAR(M.data(f, residual), a.torque_residual_sq, 1e-9 * (1 + a.torque_residual_sq));
      for (int i = 0; i < m.nl(); ++i) {  // muscles, tendons, ligaments only pull
        if (m.problem.kind[i] == PathKind::PullOnly) {
          EXPECT_GE(T.data(f, i), -1e-9 * (1 + maxAbs(a.tension_N))) << m.problem.names[i];
        }
      }
    }
  }
}

// Issue 4: the fast solver reaches Ipopt's optimum (objective within 1e-8 relative, KKT <=
// 1e-9 scaled) on the kick's frames too, warm-started frame to frame. Ipopt on three of
// them (about 0.2-0.4 s each on human53).
TEST(DistributionKick, ActiveSetMatchesIpoptOnKickFrames) {
  SOMATO_REQUIRE_KICK();
  test::RetargetedFrames& m = kickWindow();
  ForceDistributor fast(m.problem, DistributionFormulation::RelaxedQP,
                        DistributionSolver::ActiveSet);
  ForceDistributor ref(m.problem, DistributionFormulation::RelaxedQP, DistributionSolver::Ipopt);
  for (int f = 0; f < m.frames(); ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const DistributionResult a = fast.solve(m.J[f], m.tau[f], m.frame[f]);
    ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
    EXPECT_LE(a.kkt_residual, 1e-9);
    EXPECT_GT(a.at_bound, 0);
    if (f % 4 != 0) continue;
    const DistributionResult b = ref.solve(m.J[f], m.tau[f], m.frame[f]);
    ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
    EXPECT_LE(std::abs(a.objective - b.objective), 1e-8 * std::abs(b.objective));
    EXPECT_LE(a.objective, b.objective * (1 + 1e-12));
  }
}

}  // namespace distribution_kick_test
}  // namespace somato
