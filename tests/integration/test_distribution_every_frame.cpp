// Issue 4's claim for somato's active-set solver (core/src/distribution/backends/active_set.cpp),
// checked on every frame of the test motions: it reaches Ipopt's optimum -- objective within 1e-8
// relative, its own scaled KKT residual <= 1e-9 and the independent long-double KKT check of
// kkt_check.h <= 1e-9 -- for the relaxed QP and the weighted squares. The active set is
// warm-started frame to frame in motion order (as `somato distribute` runs it); Ipopt solves
// each frame from scratch with the default DistributionOptions of the other tests.
//
// Motions: human53 over the 100 frames (1 s at 100 Hz) of the synthetic motion of
// tests/integration/human53_motion.h, and the CMU 10_01 kick (BVH 4.5-5.4 s, 109 frames) of
// tests/integration/kick_motion.h (needs ../shared/data: skipped without it, failed with CI=true);
// the same frames as the benchmark's human53 and kick cases.
//
// Ipopt costs about 0.14 s per frame (35 iterations), so this file is exempt from the 3 s
// rule: each test takes 14-21 s, about 70 s CPU in all (418 Ipopt solves). The quick tests
// (test_distribution_active_set.cpp, test_distribution_kick.cpp) check KKT on short windows of
// these motions. Each test prints the largest per-frame deviations it measured.
#include "human53_motion.h"
#include "kick_motion.h"
#include "kkt_check.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace somato {
namespace distribution_every_frame_test {

/// One motion's frames: J and tau per frame (the problem's a_tau is 0 on free-joint rows).
struct Motion {
  std::string name;
  DistributionProblem problem;
  std::vector<SparseMatrixRM> J;
  std::vector<Eigen::VectorXd> tau;
  std::vector<DistributionFrame> frame;
};

const Motion& human53Motion() {
  static const Motion m = [] {
    test::ModelMotionFrames f =
        test::makeModelMotionFrames(test::modelPath("human53.xml"), 100, 100);
    Motion r{"human53", f.problem, std::move(f.J), std::move(f.tau), {}};
    for (size_t k = 0; k < f.time_s.size(); ++k) {
      DistributionFrame fr;
      fr.time_s = f.time_s[k];
      fr.index = static_cast<int>(k);
      r.frame.push_back(fr);
    }
    return r;
  }();
  return m;
}

const Motion& kickMotion() {
  static const Motion m = [] {
    test::RetargetedFrames f = test::makeKickFrames();
    return Motion{"kick", f.problem, std::move(f.J), std::move(f.tau), std::move(f.frame)};
  }();
  return m;
}

/// The largest per-frame deviations over a motion.
struct Deviations {
  double objective_rel = 0;  ///< |f_AS - f_Ipopt| / |f_Ipopt|
  int objective_frame = -1;
  double kkt_own = 0;          ///< the active set's kkt_residual
  double kkt_independent = 0;  ///< test::kktError
  double tension_rel = 0;      ///< max_i |T_AS - T_Ipopt| / (1 + max |T_Ipopt|)
  int min_at_bound = 1 << 30;
  int frames = 0;
};

/// Solves every frame of `m` in order with the active set and with Ipopt and checks that
/// they reach the same optimum.
Deviations checkEveryFrame(const Motion& m, DistributionFormulation form) {
  const DistributionProblem& p = m.problem;
  const int nl = static_cast<int>(p.kind.size());
  const bool qp = form == DistributionFormulation::RelaxedQP;
  // the objective as sum h_i (T_i - c_i)^2 + w sum a_tau,j r_j^2 (force_distribution.h)
  const Eigen::VectorXd h = qp ? (p.a_f.size() ? p.a_f : Eigen::VectorXd(Eigen::VectorXd::Ones(nl)))
                               : Eigen::VectorXd(p.max_force_N.array().square().inverse().matrix());
  const Eigen::VectorXd c = qp && p.nominal_tension_N.size()
                                ? p.nominal_tension_N
                                : Eigen::VectorXd(Eigen::VectorXd::Zero(nl));
  const double w = qp ? p.w_QP : p.w_residual;
  EXPECT_FALSE(p.nominal_tension);  // c is the constant T_s

  ForceDistributor fast(p, form, DistributionSolver::ActiveSet);
  ForceDistributor ref(p, form, DistributionSolver::Ipopt);
  Deviations d;
  for (size_t k = 0; k < m.J.size(); ++k) {
    SCOPED_TRACE(m.name + " frame " + std::to_string(k));
    const DistributionResult a = fast.solve(m.J[k], m.tau[k], m.frame[k]);
    const DistributionResult b = ref.solve(m.J[k], m.tau[k], m.frame[k]);
    EXPECT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
    EXPECT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
    if (a.status.code != StatusCode::Ok || b.status.code != StatusCode::Ok) continue;
    const double rel = std::abs(a.objective - b.objective) / std::abs(b.objective);
    EXPECT_LE(rel, 1e-8) << "active set " << a.objective << ", Ipopt " << b.objective;
    // Ipopt's point is an interior approximation: never (meaningfully) below the optimum
    EXPECT_LE(a.objective, b.objective * (1 + 1e-12));
    EXPECT_LE(a.kkt_residual, 1e-9);
    const double kkt = test::kktError(p, m.J[k], m.tau[k], h, c, w, a.tension_N);
    EXPECT_LE(kkt, 1e-9);
    EXPECT_GT(a.at_bound, 0);
    EXPECT_GT(a.tension_N.maxCoeff(), 1.0);  // the wires carry the motion's torques
    for (int i = 0; i < nl; ++i) {
      if (p.kind[i] == PathKind::PullOnly) {
        EXPECT_GE(a.tension_N[i], 0.0) << "path " << i;
      }
    }
    if (rel > d.objective_rel || d.objective_frame < 0) {
      d.objective_rel = rel;
      d.objective_frame = static_cast<int>(k);
    }
    d.kkt_own = std::max(d.kkt_own, a.kkt_residual);
    d.kkt_independent = std::max(d.kkt_independent, kkt);
    d.tension_rel = std::max(d.tension_rel, (a.tension_N - b.tension_N).cwiseAbs().maxCoeff() /
                                                (1 + b.tension_N.cwiseAbs().maxCoeff()));
    d.min_at_bound = std::min(d.min_at_bound, a.at_bound);
    ++d.frames;
  }
  EXPECT_EQ(d.frames, static_cast<int>(m.J.size()));
  std::printf(
      "[ every frame ] %s %s: %d frames; max |objective - Ipopt's| / |Ipopt's| = %.3g "
      "(frame %d); max KKT: own %.3g, independent %.3g; max |T - T_Ipopt| / (1 + "
      "max|T_Ipopt|) = %.3g; fewest paths at bound %d\n",
      m.name.c_str(), toString(form), d.frames, d.objective_rel, d.objective_frame, d.kkt_own,
      d.kkt_independent, d.tension_rel, d.min_at_bound);
  std::fflush(stdout);
  ::testing::Test::RecordProperty("max_objective_rel", std::to_string(d.objective_rel));
  ::testing::Test::RecordProperty("max_kkt_independent", std::to_string(d.kkt_independent));
  return d;
}

TEST(DistributionEveryFrame, Human53RelaxedQP) {
  const Motion& m = human53Motion();
  ASSERT_EQ(m.J.size(), 100u);
  checkEveryFrame(m, DistributionFormulation::RelaxedQP);
}

TEST(DistributionEveryFrame, Human53WeightedSquares) {
  checkEveryFrame(human53Motion(), DistributionFormulation::WeightedSquares);
}

TEST(DistributionEveryFrame, KickRelaxedQP) {
  SOMATO_REQUIRE_KICK();
  const Motion& m = kickMotion();
  ASSERT_EQ(m.J.size(), 109u);
  checkEveryFrame(m, DistributionFormulation::RelaxedQP);
}

TEST(DistributionEveryFrame, KickWeightedSquares) {
  SOMATO_REQUIRE_KICK();
  checkEveryFrame(kickMotion(), DistributionFormulation::WeightedSquares);
}

}  // namespace distribution_every_frame_test
}  // namespace somato
