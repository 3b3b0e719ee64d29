// NLopt (SLSQP) on the physiological criteria (core/src/distribution/backends/nlopt.cpp) against
// Ipopt and, for the weighted squares, against somato's active-set solver: three solvers, one
// optimum.
#include "distribution_problems.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace somato {
namespace distribution_nlopt_test {

using DF = DistributionFormulation;
using DS = DistributionSolver;

struct Small {
  test::DistributionCase c = test::makeSmallCase(12, 16, 2);
  SparseMatrixRM J = c.jacobian(3);
  Eigen::VectorXd tau;
  Small() {
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(200, 1500);
    for (int i = 0; i < c.nl(); ++i) c.problem.max_force_N[i] = u(rng);
    tau = -(J.transpose() * test::randomTensions(c.problem, 5, 100)) +
          test::randomTorques(c.ng(), 6, 2);
  }
};

using test::solveOnce;

TEST(Nlopt, WeightedSquaresThreeSolversAgree) {
  Small s;
  const DistributionResult n = solveOnce(s.c.problem, DF::WeightedSquares, DS::NLopt, s.J, s.tau);
  const DistributionResult i = solveOnce(s.c.problem, DF::WeightedSquares, DS::Ipopt, s.J, s.tau);
  const DistributionResult a =
      solveOnce(s.c.problem, DF::WeightedSquares, DS::ActiveSet, s.J, s.tau);
  ASSERT_EQ(n.status.code, StatusCode::Ok) << n.status.message;
  ASSERT_EQ(i.status.code, StatusCode::Ok) << i.status.message;
  ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
  EXPECT_NEAR(a.objective, i.objective, 1e-8 * i.objective);
  EXPECT_NEAR(n.objective, a.objective, 1e-6 * a.objective);
  EXPECT_LE(a.objective, n.objective * (1 + 1e-12));  // the exact method is never worse
  EXPECT_LE(a.kkt_residual, 1e-9);
  EXPECT_LE(n.kkt_residual, 1e-4);
}

TEST(Nlopt, WeightedCubesMatchesIpopt) {
  Small s;
  const DistributionResult n = solveOnce(s.c.problem, DF::WeightedCubes, DS::NLopt, s.J, s.tau);
  const DistributionResult i = solveOnce(s.c.problem, DF::WeightedCubes, DS::Ipopt, s.J, s.tau);
  ASSERT_EQ(n.status.code, StatusCode::Ok) << n.status.message;
  ASSERT_EQ(i.status.code, StatusCode::Ok) << i.status.message;
  EXPECT_NEAR(n.objective, i.objective, 1e-6 * i.objective);
  EXPECT_LE(i.kkt_residual, 1e-6);
  // cubes spread the load more evenly than squares: smaller largest activation
  const DistributionResult sq =
      solveOnce(s.c.problem, DF::WeightedSquares, DS::ActiveSet, s.J, s.tau);
  const auto act = [&](const Eigen::VectorXd& T) {
    return (T.array() / s.c.problem.max_force_N.array()).abs().maxCoeff();
  };
  EXPECT_LE(act(i.tension_N), act(sq.tension_N) * (1 + 1e-6));
}

TEST(Nlopt, MinMaxMatchesIpopt) {
  Small s;
  const DistributionResult n = solveOnce(s.c.problem, DF::MinMax, DS::NLopt, s.J, s.tau);
  const DistributionResult i = solveOnce(s.c.problem, DF::MinMax, DS::Ipopt, s.J, s.tau);
  ASSERT_EQ(n.status.code, StatusCode::Ok) << n.status.message;
  ASSERT_EQ(i.status.code, StatusCode::Ok) << i.status.message;
  EXPECT_NEAR(n.objective, i.objective, 1e-5 * i.objective);
}

}  // namespace distribution_nlopt_test
}  // namespace somato
