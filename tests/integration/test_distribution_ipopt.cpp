// Ipopt, the reference solver for every formulation (core/src/distribution/backends/ipopt.cpp):
// limits between formulations, infeasible exact problems, the effect of the weights, optimality
// checks.
#include "distribution_problems.h"

#include <gtest/gtest.h>

#include <cmath>

namespace somato {
namespace distribution_ipopt_test {

using DF = DistributionFormulation;
using DS = DistributionSolver;

using test::solveOnce;

class IpoptMedium : public ::testing::Test {
 protected:
  void SetUp() override {
    c_ = test::makeSmallCase(4, 80, 6);
    J_ = c_.jacobian(2);
    Tstar_ = test::randomTensions(c_.problem, 3, 100);
    feasible_tau_ = -(J_.transpose() * Tstar_);
  }
  test::DistributionCase c_;
  SparseMatrixRM J_;
  Eigen::VectorXd Tstar_, feasible_tau_;
};

TEST_F(IpoptMedium, AllFormulationsSolveAReachableTorque) {
  for (DF f : {DF::ExactQP, DF::ExactLP, DF::RelaxedLP, DF::RelaxedQP, DF::WeightedSquares,
               DF::WeightedCubes, DF::MinMax}) {
    const DistributionResult r = solveOnce(c_.problem, f, DS::Ipopt, J_, feasible_tau_);
    ASSERT_EQ(r.status.code, StatusCode::Ok) << toString(f) << ": " << r.status.message;
    EXPECT_LE(r.kkt_residual, 1e-6) << toString(f);
    for (int i = 0; i < c_.nl(); ++i) {
      if (c_.problem.kind[i] == PathKind::PullOnly) {
        EXPECT_GE(r.tension_N[i], -1e-7) << toString(f);
      }
    }
    if (f == DF::ExactQP || f == DF::ExactLP) {
      EXPECT_LE(std::sqrt(r.torque_residual_sq), 1e-7 * (1 + feasible_tau_.norm())) << toString(f);
    }
  }
}

// With a large weight the relaxed QP becomes the exact one (converges as 1/w). (The relaxed
// LP's exact penalty is checked in test_distribution_glpk.cpp: Ipopt's LP answers carry constraint
// errors that w_LP = 1e8 magnifies.)
TEST_F(IpoptMedium, RelaxedFormsTendToExactOnes) {
  DistributionProblem p = c_.problem;
  const DistributionResult lp = solveOnce(p, DF::ExactLP, DS::Ipopt, J_, feasible_tau_);
  const DistributionResult qp = solveOnce(p, DF::ExactQP, DS::Ipopt, J_, feasible_tau_);
  ASSERT_EQ(lp.status.code, StatusCode::Ok);
  ASSERT_EQ(qp.status.code, StatusCode::Ok);
  p.w_QP = 1e9;
  const DistributionResult rqp = solveOnce(p, DF::RelaxedQP, DS::Ipopt, J_, feasible_tau_);
  // relaxed objective is sum (T - T_s)^2 (no 1/2): -> 2 * exact objective
  EXPECT_NEAR(rqp.objective, 2 * qp.objective, 1e-4 * qp.objective);
  EXPECT_LE((rqp.tension_N - qp.tension_N).norm(), 1e-3 * qp.tension_N.norm());
  // the exact QP optimum is no larger than the known feasible T*
  EXPECT_LE(qp.objective, 0.5 * Tstar_.squaredNorm() * (1 + 1e-9));
}

// Too few paths for the DOFs: a random tau is outside the range of J^T -> infeasible exact
// forms, while the relaxed forms and criteria still solve.
TEST(Ipopt, InfeasibleExactRelaxedSolve) {
  test::DistributionCase c = test::makeSmallCase(5, 3, 0);
  ASSERT_GT(c.ng(), c.nl());
  const SparseMatrixRM J = c.jacobian(1);
  const Eigen::VectorXd tau = test::randomTorques(c.ng(), 2, 10);
  for (DF f : {DF::ExactQP, DF::ExactLP}) {
    const DistributionResult r = solveOnce(c.problem, f, DS::Ipopt, J, tau);
    EXPECT_EQ(r.status.code, StatusCode::Infeasible) << toString(f) << ": " << r.status.message;
    EXPECT_NE(r.status.message.find("infeasible"), std::string::npos) << r.status.message;
  }
  for (DF f : {DF::RelaxedLP, DF::RelaxedQP, DF::WeightedSquares, DF::WeightedCubes, DF::MinMax}) {
    const DistributionResult r = solveOnce(c.problem, f, DS::Ipopt, J, tau);
    EXPECT_EQ(r.status.code, StatusCode::Ok) << toString(f) << ": " << r.status.message;
    EXPECT_GT(r.torque_residual_sq, 1e-3) << toString(f);
  }
}

// Larger w: smaller torque residual (strictly for the QP; never larger for the LP, where the
// paper saw no gain), larger tension deviation.
TEST(Ipopt, WeightsTradeResidualForDeviation) {
  test::DistributionCase c = test::makeSmallCase(6, 12, 2);
  const SparseMatrixRM J = c.jacobian(3);
  const Eigen::VectorXd tau = test::randomTorques(c.ng(), 4, 20);
  double last_qp = HUGE_VAL, last_lp = HUGE_VAL, last_dev = -1;
  for (double w : {1e1, 1e3, 1e5, 1e7}) {
    DistributionProblem p = c.problem;
    p.w_QP = w;
    p.w_LP = w;
    const DistributionResult qp = solveOnce(p, DF::RelaxedQP, DS::Ipopt, J, tau);
    const DistributionResult lp = solveOnce(p, DF::RelaxedLP, DS::Ipopt, J, tau);
    ASSERT_EQ(qp.status.code, StatusCode::Ok) << qp.status.message;
    ASSERT_EQ(lp.status.code, StatusCode::Ok) << lp.status.message;
    EXPECT_LT(qp.torque_residual_sq, last_qp) << "w = " << w;
    EXPECT_GT(qp.tension_deviation_sq, last_dev) << "w = " << w;
    EXPECT_LE(lp.torque_residual_sq, last_lp * (1 + 1e-6) + 1e-12) << "w = " << w;
    last_qp = qp.torque_residual_sq;
    last_lp = lp.torque_residual_sq;
    last_dev = qp.tension_deviation_sq;
  }
}

// Min-max: at the optimum the largest |T/F| is shared by several paths (the load is levelled).
TEST_F(IpoptMedium, MinMaxLevelsTheLoad) {
  const DistributionResult r = solveOnce(c_.problem, DF::MinMax, DS::Ipopt, J_, feasible_tau_);
  ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.message;
  const Eigen::ArrayXd act = (r.tension_N.array() / c_.problem.max_force_N.array()).abs();
  const double s = act.maxCoeff();
  int at_max = 0;
  for (int i = 0; i < act.size(); ++i) at_max += act[i] > s * (1 - 1e-5);
  EXPECT_GE(at_max, 2);
  // never worse than the QP's distribution in the min-max sense
  const DistributionResult qp = solveOnce(c_.problem, DF::RelaxedQP, DS::Ipopt, J_, feasible_tau_);
  const double s_qp = (qp.tension_N.array() / c_.problem.max_force_N.array()).abs().maxCoeff();
  EXPECT_LE(s, s_qp * (1 + 1e-6) + c_.problem.w_residual * qp.torque_residual_sq);
}

}  // namespace distribution_ipopt_test
}  // namespace somato
