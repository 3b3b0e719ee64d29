// somato's active-set solver (core/src/distribution/backends/active_set.cpp) against Ipopt on
// human-sized problems, with KKT conditions checked independently here.
#include "distribution_problems.h"
#include "human53_motion.h"
#include "kkt_check.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace somato {
namespace distribution_active_set_test {

using test::DistributionCase;
using test::kktError;

class ActiveSetHuman : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { c_ = new DistributionCase(test::makeHumanSizedCase()); }
  static void TearDownTestSuite() { delete c_; }
  static DistributionCase* c_;
};
DistributionCase* ActiveSetHuman::c_ = nullptr;

TEST_F(ActiveSetHuman, ReferenceSize) {
  EXPECT_EQ(c_->nl(), 547);
  const SparseMatrixRM J = c_->jacobian(1);
  EXPECT_EQ(J.rows(), 547);
  EXPECT_EQ(J.cols(), c_->ng());
  EXPECT_GT(J.nonZeros(), 547);
}

// Same optimum as Ipopt: objective within 1e-8 relative, our KKT residual <= 1e-9, for random
// torques (many wires at bound) and reachable torques tau = -J^T T*.
TEST_F(ActiveSetHuman, MatchesIpoptRelaxedQP) {
  DistributionOptions opt;
  ForceDistributor fast(c_->problem, DistributionFormulation::RelaxedQP,
                        DistributionSolver::ActiveSet, opt);
  ForceDistributor ref(c_->problem, DistributionFormulation::RelaxedQP, DistributionSolver::Ipopt,
                       opt);
  for (unsigned k = 0; k < 2; ++k) {
    const SparseMatrixRM J = c_->jacobian(10 + k);
    const Eigen::VectorXd tau =
        k % 2 ? test::randomTorques(c_->ng(), 100 + k)
              : Eigen::VectorXd(-(J.transpose() * test::randomTensions(c_->problem, 200 + k)));
    const DistributionResult a = fast.solve(J, tau);
    const DistributionResult b = ref.solve(J, tau);
    ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
    ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
    SCOPED_TRACE("problem " + std::to_string(k));
    EXPECT_LE(std::abs(a.objective - b.objective), 1e-8 * std::abs(b.objective));
    EXPECT_LE(a.objective, b.objective * (1 + 1e-12));  // Ipopt's is an interior approximation
    EXPECT_LE(a.kkt_residual, 1e-9);
    const Eigen::VectorXd h = Eigen::VectorXd::Ones(c_->nl());
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(c_->nl());
    EXPECT_LE(kktError(c_->problem, J, tau, h, zero, c_->problem.w_QP, a.tension_N), 1e-9);
    EXPECT_LE((a.tension_N - b.tension_N).cwiseAbs().maxCoeff(),
              1e-4 * (1 + b.tension_N.cwiseAbs().maxCoeff()));
    EXPECT_GT(a.at_bound, 0);
    for (int i = 0; i < c_->nl(); ++i)
      if (c_->problem.kind[i] == PathKind::PullOnly) {
        EXPECT_GE(a.tension_N[i], 0.0);
      }
  }
}

TEST_F(ActiveSetHuman, MatchesIpoptWeightedSquares) {
  DistributionProblem p = c_->problem;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(100, 3000);
  for (int i = 0; i < p.max_force_N.size(); ++i) p.max_force_N[i] = u(rng);
  ForceDistributor fast(p, DistributionFormulation::WeightedSquares, DistributionSolver::ActiveSet);
  ForceDistributor ref(p, DistributionFormulation::WeightedSquares, DistributionSolver::Ipopt);
  const SparseMatrixRM J = c_->jacobian(31);
  const Eigen::VectorXd tau = test::randomTorques(c_->ng(), 32);
  const DistributionResult a = fast.solve(J, tau);
  const DistributionResult b = ref.solve(J, tau);
  ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
  ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
  EXPECT_LE(std::abs(a.objective - b.objective), 1e-8 * std::abs(b.objective));
  EXPECT_LE(a.kkt_residual, 1e-9);
  const Eigen::VectorXd h = p.max_force_N.array().square().inverse().matrix();
  EXPECT_LE(
      kktError(c_->problem, J, tau, h, Eigen::VectorXd::Zero(c_->nl()), p.w_residual, a.tension_N),
      1e-9);
}

// Over a smooth sequence of poses the warm start reuses the previous active set: later frames
// need few factorisations, and cold and warm solves reach the same optimum.
TEST_F(ActiveSetHuman, WarmStartOverSequence) {
  ForceDistributor warm(c_->problem, DistributionFormulation::RelaxedQP,
                        DistributionSolver::ActiveSet);
  DistributionOptions cold_opt;
  cold_opt.warm_start = false;
  ForceDistributor cold(c_->problem, DistributionFormulation::RelaxedQP,
                        DistributionSolver::ActiveSet, cold_opt);
  const Eigen::VectorXd T0 = test::randomTensions(c_->problem, 5);
  int warm_iters = 0, cold_iters = 0;
  for (int f = 0; f < 10; ++f) {
    const SparseMatrixRM J = c_->jacobian(3, 0.02 * f);
    const Eigen::VectorXd tau = -(J.transpose() * T0) + test::randomTorques(c_->ng(), 9, 1.0);
    DistributionFrame frame;
    frame.index = f;
    const DistributionResult a = warm.solve(J, tau, frame);
    const DistributionResult b = cold.solve(J, tau, frame);
    ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
    ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
    EXPECT_NEAR(a.objective, b.objective, 1e-10 * b.objective);
    EXPECT_LE(a.kkt_residual, 1e-9);
    if (f > 0) {
      warm_iters += a.iterations;
      cold_iters += b.iterations;
    }
  }
  EXPECT_LT(warm_iters, cold_iters);
}

// Larger w_QP: smaller torque residual (monotone), larger deviation from T_s (the paper).
TEST_F(ActiveSetHuman, LargerWeightSmallerResidual) {
  const SparseMatrixRM J = c_->jacobian(41);
  const Eigen::VectorXd tau = test::randomTorques(c_->ng(), 42);
  double last_res = HUGE_VAL, last_dev = -1;
  for (double w : {1e2, 1e4, 1e6, 1e8}) {
    DistributionProblem p = c_->problem;
    p.w_QP = w;
    ForceDistributor fd(p, DistributionFormulation::RelaxedQP, DistributionSolver::ActiveSet);
    const DistributionResult r = fd.solve(J, tau);
    ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.message;
    EXPECT_LT(r.torque_residual_sq, last_res) << "w = " << w;
    EXPECT_GT(r.tension_deviation_sq, last_dev) << "w = " << w;
    last_res = r.torque_residual_sq;
    last_dev = r.tension_deviation_sq;
  }
}

// A non-zero nominal tension T_s (constant and from a callback) and non-uniform weights.
TEST(ActiveSet, NominalTensionsAndWeightsMatchIpopt) {
  DistributionCase c = test::makeSmallCase(3, 40, 6);
  DistributionProblem p = c.problem;
  p.nominal_tension_N = test::randomTensions(p, 11, 50, 0.0);
  p.a_f = Eigen::VectorXd::LinSpaced(c.nl(), 0.5, 2.0);
  p.a_tau = Eigen::VectorXd::LinSpaced(c.ng(), 2.0, 0.25);
  p.nominal_tension = [](double t, const Eigen::VectorXd&, const Eigen::VectorXd&,
                         Eigen::VectorXd& Ts) { Ts *= 1 + t; };
  ForceDistributor fast(p, DistributionFormulation::RelaxedQP, DistributionSolver::ActiveSet);
  ForceDistributor ref(p, DistributionFormulation::RelaxedQP, DistributionSolver::Ipopt);
  const SparseMatrixRM J = c.jacobian(5);
  const Eigen::VectorXd tau = test::randomTorques(c.ng(), 6, 20);
  DistributionFrame frame;
  frame.time_s = 0.5;
  const DistributionResult a = fast.solve(J, tau, frame);
  const DistributionResult b = ref.solve(J, tau, frame);
  ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
  ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
  EXPECT_LE(std::abs(a.objective - b.objective), 1e-8 * std::abs(b.objective));
  EXPECT_LE(a.kkt_residual, 1e-9);
  // the metric uses T_s of this frame: 1.5 * constant
  const Eigen::VectorXd Ts = 1.5 * p.nominal_tension_N;
  EXPECT_NEAR(a.tension_deviation_sq, (a.tension_N - Ts).squaredNorm(),
              1e-9 * a.tension_deviation_sq);
}

// The real model: human53 over a smooth motion (the synthetic motion of `somato motion synth`,
// tau_G from inverse dynamics; free-joint rows are residuals, a_tau = 0). Its J is sparse,
// so the active set runs on the sparse LDL^T with rank-one updates. Warm-started frame to
// frame, every frame of the first 8 satisfies KKT (own and independent measure <= 1e-9), for
// the relaxed QP and the weighted squares. Ipopt's optimum on every frame of this motion (100
// frames) and of the kick: test_distribution_every_frame.cpp (about 0.14 s per Ipopt solve).
TEST(ActiveSetHuman53, MotionFramesSatisfyKKT) {
  const std::string path = test::modelPath("human53.xml");
  test::ModelMotionFrames m = test::makeModelMotionFrames(path, 8, 100);
  ASSERT_EQ(m.J[0].rows(), m.nl());
  ASSERT_EQ(m.J[0].cols(), m.ng());
  DistributionProblem p = m.problem;
  for (DistributionFormulation f :
       {DistributionFormulation::RelaxedQP, DistributionFormulation::WeightedSquares}) {
    SCOPED_TRACE(toString(f));
    ForceDistributor fast(p, f, DistributionSolver::ActiveSet);
    const bool qp = f == DistributionFormulation::RelaxedQP;
    const Eigen::VectorXd h =
        qp ? Eigen::VectorXd::Ones(m.nl())
           : Eigen::VectorXd(p.max_force_N.array().square().inverse().matrix());
    for (size_t k = 0; k < m.J.size(); ++k) {
      SCOPED_TRACE("frame " + std::to_string(k));
      const DistributionResult a = fast.solve(m.J[k], m.tau[k]);
      ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
      EXPECT_LE(a.kkt_residual, 1e-9);
      EXPECT_LE(kktError(p, m.J[k], m.tau[k], h, Eigen::VectorXd::Zero(m.nl()),
                         qp ? p.w_QP : p.w_residual, a.tension_N),
                1e-9);
      EXPECT_GT(a.at_bound, 0);
      EXPECT_GT(a.tension_N.maxCoeff(), 1.0);  // the wires carry the motion's torques
    }
  }
}

}  // namespace distribution_active_set_test
}  // namespace somato
