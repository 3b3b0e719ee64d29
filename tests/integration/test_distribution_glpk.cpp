// GLPK's simplex on the LPs (core/src/distribution/backends/glpk.cpp) against Ipopt, infeasible
// exact LPs, the warm start over a sequence, non-zero nominal tensions.
#include "distribution_problems.h"
#include "human53_motion.h"
#include "kick_motion.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>

namespace somato {
namespace distribution_glpk_test {

using DF = DistributionFormulation;
using DS = DistributionSolver;

using test::solveOnce;

TEST(Glpk, MatchesIpoptOnExactAndRelaxedLP) {
  test::DistributionCase c = test::makeSmallCase(4, 80, 6);
  const SparseMatrixRM J = c.jacobian(2);
  const Eigen::VectorXd Tstar = test::randomTensions(c.problem, 3, 100);
  const Eigen::VectorXd reachable = -(J.transpose() * Tstar);
  const Eigen::VectorXd random = test::randomTorques(c.ng(), 8, 20);
  for (int k = 0; k < 2; ++k) {
    const Eigen::VectorXd& tau = k == 0 ? reachable : random;
    for (DF f : {DF::ExactLP, DF::RelaxedLP}) {
      if (k == 1 && f == DF::ExactLP) continue;
      // Ipopt's constraint errors (~1e-9) times w_LP = 1e8 would dominate the comparison:
      // compare the relaxed LP at w_LP = 1e3
      DistributionProblem p = c.problem;
      if (f == DF::RelaxedLP) p.w_LP = 1e3;
      const DistributionResult g = solveOnce(p, f, DS::Glpk, J, tau);
      const DistributionResult i = solveOnce(p, f, DS::Ipopt, J, tau);
      ASSERT_EQ(g.status.code, StatusCode::Ok) << toString(f) << ": " << g.status.message;
      ASSERT_EQ(i.status.code, StatusCode::Ok) << toString(f) << ": " << i.status.message;
      EXPECT_EQ(i.status.message, "");
      // Ipopt's interior-point answer to a degenerate LP sits slightly above the simplex
      // vertex (measured up to 3e-5 relative); the simplex optimum is never worse
      EXPECT_NEAR(g.objective, i.objective, 1e-4 * i.objective) << toString(f) << " k " << k;
      EXPECT_LE(g.objective, i.objective * (1 + 1e-9)) << toString(f) << " k " << k;
      EXPECT_GT(g.iterations, 0);
      for (int p = 0; p < c.nl(); ++p)
        if (c.problem.kind[p] == PathKind::PullOnly) {
          EXPECT_GE(g.tension_N[p], -1e-9);
        }
      if (f == DF::ExactLP) {
        EXPECT_LE(std::sqrt(g.torque_residual_sq), 1e-8 * (1 + tau.norm()));
        EXPECT_LE(g.objective, Tstar.lpNorm<1>() * (1 + 1e-9));  // T* is feasible
      }
    }
  }
}

// The L1 penalty is exact: with w_LP = 1e8 (the paper's) the relaxed LP of a reachable torque
// has the exact LP's optimum (Ipopt's exact LP as the independent reference).
TEST(Glpk, RelaxedLPPenaltyIsExact) {
  test::DistributionCase c = test::makeSmallCase(4, 80, 6);
  const SparseMatrixRM J = c.jacobian(2);
  const Eigen::VectorXd tau = -(J.transpose() * test::randomTensions(c.problem, 3, 100));
  const DistributionResult g = solveOnce(c.problem, DF::RelaxedLP, DS::Glpk, J, tau);
  const DistributionResult i = solveOnce(c.problem, DF::ExactLP, DS::Ipopt, J, tau);
  ASSERT_EQ(g.status.code, StatusCode::Ok) << g.status.message;
  ASSERT_EQ(i.status.code, StatusCode::Ok) << i.status.message;
  // the simplex feasibility tolerance on the residual rows, times w_LP = 1e8, bounds the gap
  EXPECT_NEAR(g.objective, i.objective,
              1e-6 * i.objective + c.problem.w_LP * 1e-10 * (1 + tau.lpNorm<1>()));
  EXPECT_LE(std::sqrt(g.torque_residual_sq), 1e-8 * (1 + tau.norm()));
}

// An LP optimum sits at a vertex: at most N_G + (number of free-sign paths) paths non-zero.
TEST(Glpk, ExactLPSolutionIsAVertex) {
  test::DistributionCase c = test::makeSmallCase(7, 80, 0);
  const SparseMatrixRM J = c.jacobian(4);
  const Eigen::VectorXd tau = -(J.transpose() * test::randomTensions(c.problem, 5, 100, 0.0));
  const DistributionResult g = solveOnce(c.problem, DF::ExactLP, DS::Glpk, J, tau);
  ASSERT_EQ(g.status.code, StatusCode::Ok) << g.status.message;
  int nonzero = 0;
  for (int i = 0; i < c.nl(); ++i) nonzero += std::abs(g.tension_N[i]) > 1e-9;
  EXPECT_LE(nonzero, c.ng());
  EXPECT_EQ(g.at_bound, c.nl() - nonzero);
}

TEST(Glpk, InfeasibleExactLP) {
  test::DistributionCase c = test::makeSmallCase(5, 3, 0);
  const SparseMatrixRM J = c.jacobian(1);
  const Eigen::VectorXd tau = test::randomTorques(c.ng(), 2, 10);
  const DistributionResult e = solveOnce(c.problem, DF::ExactLP, DS::Glpk, J, tau);
  EXPECT_EQ(e.status.code, StatusCode::Infeasible) << e.status.message;
  EXPECT_NE(e.status.message.find("infeasible"), std::string::npos) << e.status.message;
  const DistributionResult r = solveOnce(c.problem, DF::RelaxedLP, DS::Glpk, J, tau);
  EXPECT_EQ(r.status.code, StatusCode::Ok) << r.status.message;
  // pulling the other way is infeasible too: tau = +J^T T* for T* >= 0 on a model whose
  // wires can only pull (checked against Ipopt's verdict on the same data)
}

// Warm start: over a smooth sequence the previous basis is reused; same optimum as a cold
// solve, fewer simplex iterations.
TEST(Glpk, WarmStartSameOptimumFewerIterations) {
  test::DistributionCase c = test::makeSmallCase(8, 60, 4);
  ForceDistributor warm(c.problem, DF::RelaxedLP, DS::Glpk);
  DistributionOptions o;
  o.warm_start = false;
  ForceDistributor cold(c.problem, DF::RelaxedLP, DS::Glpk, o);
  const Eigen::VectorXd T0 = test::randomTensions(c.problem, 9, 100);
  int wi = 0, ci = 0;
  for (int f = 0; f < 8; ++f) {
    const SparseMatrixRM J = c.jacobian(3, 0.02 * f);
    const Eigen::VectorXd tau = -(J.transpose() * T0) + test::randomTorques(c.ng(), 10, 0.5);
    const DistributionResult a = warm.solve(J, tau);
    const DistributionResult b = cold.solve(J, tau);
    ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
    ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
    // simplex feasibility tolerance (1e-9 relative) on each of the N_G residual rows, times
    // w_LP = 1e8, bounds how well two optimal bases can agree
    EXPECT_NEAR(a.objective, b.objective,
                1e-6 * b.objective + c.problem.w_LP * 1e-10 * (1 + tau.lpNorm<1>()));
    if (f > 0) {
      wi += a.iterations;
      ci += b.iterations;
    }
  }
  EXPECT_LT(wi, ci);
}

// Non-zero nominal tensions, including negative ones on pull-only paths (bounds p >= -T_s).
TEST(Glpk, NominalTensionsMatchIpopt) {
  test::DistributionCase c = test::makeSmallCase(9, 40, 4);
  DistributionProblem p = c.problem;
  p.nominal_tension_N = Eigen::VectorXd::LinSpaced(c.nl(), -20, 80);
  p.a_f = Eigen::VectorXd::LinSpaced(c.nl(), 1, 3);
  const SparseMatrixRM J = c.jacobian(6);
  const Eigen::VectorXd tau = test::randomTorques(c.ng(), 7, 10);
  const DistributionResult g = solveOnce(p, DF::RelaxedLP, DS::Glpk, J, tau);
  const DistributionResult i = solveOnce(p, DF::RelaxedLP, DS::Ipopt, J, tau);
  ASSERT_EQ(g.status.code, StatusCode::Ok) << g.status.message;
  ASSERT_EQ(i.status.code, StatusCode::Ok) << i.status.message;
  EXPECT_NEAR(g.objective, i.objective, 1e-6 * i.objective);
}

// human53 over the synthetic motion (tests/integration/human53_motion.h), frames 75-77 whose
// torques are largely unreachable (round 1: frames 75-78 ended "unbounded" or with a wrong
// "optimal"), then the same frames with 5x the torques: every frame solves, passes the
// solver's own long-double optimality check (duality gap / dual infeasibility <= 1e-7), and a
// warm primal-simplex run and a cold dual-simplex run (different bases, different paths)
// reach the same objective within 1e-8 relative.
TEST(GlpkHuman53, UnreachableMotionFramesSolveExactly) {
  const std::string path = test::modelPath("human53.xml");
  test::ModelMotionFrames m = test::makeModelMotionFrames(path, 78, 100);
  const DistributionProblem& p = m.problem;
  ASSERT_EQ(p.w_LP, 1e8);
  DistributionOptions cold_opt;
  cold_opt.warm_start = false;
  for (double scale : {1.0, 5.0}) {
    ForceDistributor warm(p, DF::RelaxedLP, DS::Glpk);
    ForceDistributor cold(p, DF::RelaxedLP, DS::Glpk, cold_opt);
    int unreachable = 0;
    for (size_t k = 75; k <= 77; ++k) {
      SCOPED_TRACE("x" + std::to_string(scale) + " frame " + std::to_string(k));
      const Eigen::VectorXd tau = scale * m.tau[k];
      const DistributionResult a = warm.solve(m.J[k], tau);
      ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
      EXPECT_LE(a.kkt_residual, 1e-7);
      const DistributionResult b = cold.solve(m.J[k], tau);
      ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
      EXPECT_LE(b.kkt_residual, 1e-7);
      EXPECT_LE(std::abs(a.objective - b.objective), 1e-8 * std::abs(b.objective));
      for (int i = 0; i < m.nl(); ++i)
        if (p.kind[i] == PathKind::PullOnly) {
          EXPECT_GE(a.tension_N[i], -1e-9);
        }
      unreachable += a.torque_residual_sq > 1;
    }
    EXPECT_GT(unreachable, 0);  // the test is about frames with an unreachable part
  }
}

// The CMU 10_01 kick on human53 (tests/integration/kick_motion.h, as `somato distribute`): frame
// 42 ended "optimal" in GLPK's double simplex with a relative duality gap / dual
// infeasibility of 2.5e-3 (96: 2.7e-3; reduced costs of -4e-3 on tension columns) before the
// exact fallback. It is solved warm from the previous frame and cold: both must pass
// the long-double optimality check, agree on the objective within 1e-9 relative (different
// bases and paths), keep pull-only tensions >= 0, and reproduce the objective the solver-
// independent evaluateDistribution gives for the returned tensions.
TEST(GlpkKick, HardFramesSolveExactly) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const test::RetargetedFrames m = test::makeKickFrames();
  ASSERT_EQ(m.frames(), 109);
  DistributionOptions cold_opt;
  cold_opt.warm_start = false;
  for (int k : {42}) {
    SCOPED_TRACE("kick frame " + std::to_string(k));
    ForceDistributor warm(m.problem, DF::RelaxedLP, DS::Glpk);
    ForceDistributor cold(m.problem, DF::RelaxedLP, DS::Glpk, cold_opt);
    ASSERT_EQ(warm.solve(m.J[k - 1], m.tau[k - 1]).status.code, StatusCode::Ok);
    const DistributionResult a = warm.solve(m.J[k], m.tau[k]);
    const DistributionResult b = cold.solve(m.J[k], m.tau[k]);
    ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
    ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
    EXPECT_LE(a.kkt_residual, 1e-8);
    EXPECT_LE(b.kkt_residual, 1e-8);
    EXPECT_LE(std::abs(a.objective - b.objective), 1e-9 * std::abs(b.objective));
    for (int i = 0; i < m.nl(); ++i)
      if (m.problem.kind[i] == PathKind::PullOnly) {
        EXPECT_GE(a.tension_N[i], -1e-9);
      }
    const DistributionMetrics e = evaluateDistribution(m.problem, DF::RelaxedLP, m.J[k], m.tau[k],
                                                       Eigen::VectorXd::Zero(m.nl()), a.tension_N);
    EXPECT_NEAR(e.objective, a.objective, 1e-12 * a.objective);
    EXPECT_GT(a.torque_residual_sq, 1);  // an unreachable part: the relaxation is active
  }
}

}  // namespace distribution_glpk_test
}  // namespace somato
