// Force distribution driver (core/src/distribution/force_distribution.cpp): problem checks, names,
// the metrics, bad-number handling, the nominal-tension callback, the exact-QP round trip, and two
// formulations that coincide (weighted squares = relaxed QP with a_f = 1/F_max^2).
#include "distribution_problems.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <limits>

namespace somato {
namespace force_distribution_test {

using DF = DistributionFormulation;
using DS = DistributionSolver;

TEST(ForceDistribution, NamesRoundTripAndSupport) {
  for (DF f : {DF::ExactQP, DF::ExactLP, DF::RelaxedLP, DF::RelaxedQP, DF::WeightedSquares,
               DF::WeightedCubes, DF::MinMax}) {
    EXPECT_EQ(parseFormulation(toString(f)), f);
    EXPECT_TRUE(isSupported(f, DS::Ipopt));  // the reference solves everything
  }
  for (DS s : {DS::Ipopt, DS::Glpk, DS::NLopt, DS::ActiveSet})
    EXPECT_EQ(parseSolver(toString(s)), s);
  EXPECT_EQ(parseFormulation("qp"), DF::RelaxedQP);
  EXPECT_EQ(parseFormulation("lp"), DF::RelaxedLP);
  EXPECT_THROW(parseFormulation("simplex"), std::invalid_argument);
  EXPECT_THROW(parseSolver("ooqp"), std::invalid_argument);
  EXPECT_TRUE(isSupported(DF::RelaxedLP, DS::Glpk));
  EXPECT_FALSE(isSupported(DF::RelaxedQP, DS::Glpk));
  EXPECT_TRUE(isSupported(DF::WeightedSquares, DS::ActiveSet));
  EXPECT_FALSE(isSupported(DF::ExactQP, DS::ActiveSet));
  EXPECT_TRUE(isSupported(DF::MinMax, DS::NLopt));
}

TEST(ForceDistribution, ProblemFromModel) {
  test::DistributionCase c = test::makeSmallCase(1, 10, 3);
  const Model& m = c.system->model();
  ASSERT_EQ(c.nl(), 13);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(c.problem.kind[i], PathKind::PullOnly);
  for (int i = 10; i < 13; ++i) EXPECT_EQ(c.problem.kind[i], PathKind::FreeSign);
  EXPECT_EQ(c.problem.names[0], m.wires[0].name);
  EXPECT_EQ(c.problem.names[10], m.cartilages[0].name);
  for (int i = 0; i < 13; ++i) {
    const double expect =
        i < 10 && m.wires[i].max_isometric_force_N ? *m.wires[i].max_isometric_force_N : 1000.0;
    EXPECT_EQ(c.problem.max_force_N[i], expect);
  }
}

TEST(ForceDistribution, RejectsBadProblems) {
  DistributionProblem p;
  EXPECT_THROW(ForceDistributor(p, DF::RelaxedQP, DS::Ipopt), std::invalid_argument);  // empty
  p.kind.assign(4, PathKind::PullOnly);
  p.a_f = Eigen::VectorXd::Ones(3);
  EXPECT_THROW(ForceDistributor(p, DF::RelaxedQP, DS::Ipopt), std::invalid_argument);
  p.a_f = Eigen::VectorXd::Ones(4);
  p.a_f[2] = 0;
  try {
    ForceDistributor fd(p, DF::RelaxedQP, DS::Ipopt);
    FAIL() << "accepted a zero weight";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("a_f[2]"), std::string::npos) << e.what();
  }
  p.a_f.resize(0);
  p.w_QP = -1;
  EXPECT_THROW(ForceDistributor(p, DF::RelaxedQP, DS::Ipopt), std::invalid_argument);
  p.w_QP = 1e6;
  EXPECT_THROW(ForceDistributor(p, DF::RelaxedQP, DS::Glpk), std::invalid_argument);
  EXPECT_NO_THROW(ForceDistributor(p, DF::RelaxedQP, DS::ActiveSet));
}

// A NaN in tau or J, a wrong size or a failing callback: status InvalidInput naming the
// frame and the entry, NaN tensions, and the next good frame solves normally.
TEST(ForceDistribution, BadNumbersGiveInvalidInput) {
  test::DistributionCase c = test::makeSmallCase(2, 30, 4);
  ForceDistributor fd(c.problem, DF::RelaxedQP, DS::ActiveSet);
  const SparseMatrixRM J = c.jacobian(1);
  Eigen::VectorXd tau = test::randomTorques(c.ng(), 3, 10);
  DistributionFrame frame;
  frame.index = 7;
  frame.time_s = 0.07;
  Eigen::VectorXd bad = tau;
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  const DistributionResult r1 = fd.solve(J, bad, frame);
  EXPECT_EQ(r1.status.code, StatusCode::InvalidInput);
  EXPECT_NE(r1.status.message.find("frame 7"), std::string::npos) << r1.status.message;
  EXPECT_NE(r1.status.message.find("tau_G[2]"), std::string::npos) << r1.status.message;
  EXPECT_TRUE(r1.tension_N.array().isNaN().all());

  SparseMatrixRM Jbad = J;
  Jbad.valuePtr()[5] = std::numeric_limits<double>::infinity();
  const DistributionResult r2 = fd.solve(Jbad, tau, frame);
  EXPECT_EQ(r2.status.code, StatusCode::InvalidInput);
  EXPECT_NE(r2.status.message.find("J("), std::string::npos) << r2.status.message;

  const DistributionResult r3 = fd.solve(J, Eigen::VectorXd::Zero(c.ng() + 1), frame);
  EXPECT_EQ(r3.status.code, StatusCode::InvalidInput);
  EXPECT_NE(r3.status.message.find("columns"), std::string::npos) << r3.status.message;

  const DistributionResult r4 = fd.solve(J, tau, frame);
  EXPECT_EQ(r4.status.code, StatusCode::Ok) << r4.status.message;
  EXPECT_TRUE(r4.tension_N.allFinite());

  DistributionProblem p = c.problem;
  p.nominal_tension = [](double, const Eigen::VectorXd&, const Eigen::VectorXd&,
                         Eigen::VectorXd& Ts) { Ts[1] = std::nan(""); };
  ForceDistributor fd2(p, DF::RelaxedQP, DS::Ipopt);
  const DistributionResult r5 = fd2.solve(J, tau, frame);
  EXPECT_EQ(r5.status.code, StatusCode::InvalidInput);
  EXPECT_NE(r5.status.message.find("path 1"), std::string::npos) << r5.status.message;
  p.nominal_tension = [](double, const Eigen::VectorXd&, const Eigen::VectorXd&, Eigen::VectorXd&) {
    throw std::runtime_error("no EMG for this frame");
  };
  ForceDistributor fd3(p, DF::RelaxedQP, DS::Ipopt);
  const DistributionResult r6 = fd3.solve(J, tau, frame);
  EXPECT_EQ(r6.status.code, StatusCode::InvalidInput);
  EXPECT_NE(r6.status.message.find("no EMG"), std::string::npos) << r6.status.message;
}

// The metrics against hand computation on a 3-path, 2-DOF problem.
TEST(ForceDistribution, MetricsByHand) {
  DistributionProblem p;
  p.kind = {PathKind::PullOnly, PathKind::PullOnly, PathKind::FreeSign};
  p.w_QP = 10;
  p.w_LP = 100;
  p.w_residual = 5;
  p.max_force_N = Eigen::Vector3d(100, 200, 400);
  SparseMatrixRM J(3, 2);
  J.insert(0, 0) = 0.05;
  J.insert(1, 0) = -0.02;
  J.insert(1, 1) = 0.03;
  J.insert(2, 1) = 0.1;
  J.makeCompressed();
  const Eigen::Vector2d tau(-3, 1);
  const Eigen::Vector3d Ts(10, 0, 0), T(50, 0, -20);
  // r = tau + J^T T = (-3 + 2.5, 1 - 2) = (-0.5, -1)
  const double rsq = 0.25 + 1;
  const DistributionMetrics qp = evaluateDistribution(p, DF::RelaxedQP, J, tau, Ts, T);
  EXPECT_DOUBLE_EQ(qp.torque_residual_sq, rsq);
  EXPECT_DOUBLE_EQ(qp.tension_deviation_sq, 1600 + 400);
  EXPECT_DOUBLE_EQ(qp.objective, 2000 + 10 * rsq);
  EXPECT_EQ(qp.at_bound, 1);
  EXPECT_DOUBLE_EQ(evaluateDistribution(p, DF::ExactQP, J, tau, Ts, T).objective, 1000);
  EXPECT_DOUBLE_EQ(evaluateDistribution(p, DF::ExactLP, J, tau, Ts, T).objective, 60);
  EXPECT_DOUBLE_EQ(evaluateDistribution(p, DF::RelaxedLP, J, tau, Ts, T).objective, 60 + 100 * 1.5);
  // the criteria in x = (T - T_s) / F_max = (0.4, 0, -0.05)
  EXPECT_DOUBLE_EQ(evaluateDistribution(p, DF::WeightedSquares, J, tau, Ts, T).objective,
                   0.16 + 0.0025 + 5 * rsq);
  EXPECT_DOUBLE_EQ(evaluateDistribution(p, DF::WeightedCubes, J, tau, Ts, T).objective,
                   0.064 + 0.000125 + 5 * rsq);
  EXPECT_DOUBLE_EQ(evaluateDistribution(p, DF::MinMax, J, tau, Ts, T).objective,
                   0.4 + p.minmax_quadratic * (0.16 + 0.0025) + 5 * rsq);
  // path 2 a passive (Deviation) path: quadratic in every criterion
  DistributionProblem pd = p;
  pd.role = {PathRole::Criterion, PathRole::Criterion, PathRole::Deviation};
  EXPECT_DOUBLE_EQ(evaluateDistribution(pd, DF::WeightedCubes, J, tau, Ts, T).objective,
                   0.064 + 0.0025 + 5 * rsq);
  EXPECT_DOUBLE_EQ(evaluateDistribution(pd, DF::MinMax, J, tau, Ts, T).objective,
                   0.4 + p.minmax_quadratic * 0.16 + 0.0025 + 5 * rsq);
  EXPECT_GT(qp.kkt_residual, 0.01);  // not an optimum
  EXPECT_THROW(evaluateDistribution(p, DF::RelaxedQP, J, Eigen::Vector3d::Zero(), Ts, T),
               std::invalid_argument);
}

// Round trip on the reference size: T* >= 0, tau = -J^T T*, the exact QP reproduces tau and
// satisfies KKT (multipliers recovered here by least squares on the free paths).
TEST(ForceDistribution, ExactQPRoundTripHumanSized) {
  test::DistributionCase c = test::makeHumanSizedCase();
  const SparseMatrixRM J = c.jacobian(21);
  const Eigen::VectorXd Tstar = test::randomTensions(c.problem, 22);
  const Eigen::VectorXd tau = -(J.transpose() * Tstar);
  ForceDistributor fd(c.problem, DF::ExactQP, DS::Ipopt);
  const DistributionResult r = fd.solve(J, tau);
  ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.message;
  EXPECT_LE(std::sqrt(r.torque_residual_sq), 1e-8 * (1 + tau.norm()));
  // objective <= that of T* (T* is feasible)
  EXPECT_LE(r.objective, 0.5 * Tstar.squaredNorm() + 1e-6);
  // KKT: a (T - T_s) + J nu - mu = 0, mu >= 0, mu_i T_i = 0
  const Eigen::MatrixXd Jd(J);
  const double tmax = r.tension_N.cwiseAbs().maxCoeff();
  std::vector<int> free;
  for (int i = 0; i < c.nl(); ++i)
    if (c.problem.kind[i] == PathKind::FreeSign || r.tension_N[i] > 1e-6 * tmax) free.push_back(i);
  Eigen::MatrixXd Jf(free.size(), c.ng());
  Eigen::VectorXd gf(free.size());
  for (size_t k = 0; k < free.size(); ++k) {
    Jf.row(k) = Jd.row(free[k]);
    gf[k] = r.tension_N[free[k]];
  }
  const Eigen::VectorXd nu = Jf.completeOrthogonalDecomposition().solve(-gf);
  const Eigen::VectorXd mu = r.tension_N + Jd * nu;  // = stationarity residual on free paths
  double stat = 0, dual = 0;
  for (int i = 0; i < c.nl(); ++i) {
    const bool is_free = c.problem.kind[i] == PathKind::FreeSign || r.tension_N[i] > 1e-6 * tmax;
    if (is_free)
      stat = std::max(stat, std::abs(mu[i]));
    else
      dual = std::max(dual, -mu[i]);
    if (c.problem.kind[i] == PathKind::PullOnly) {
      EXPECT_GE(r.tension_N[i], -1e-8);
    }
  }
  EXPECT_LE(stat, 1e-5 * (1 + tmax));
  EXPECT_LE(dual, 1e-5 * (1 + tmax));
}

// Where two formulations coincide, every solver of either gives the same optimum: the
// weighted squares sum (T_i/F_max,i)^2 + w_residual sum a_tau r^2 is the relaxed QP with
// a_f = 1/F_max^2, T_s = 0 and w_QP = w_residual. F_max varied per path, a_tau per DOF, cartilages
// in.
TEST(ForceDistribution, WeightedSquaresIsRelaxedQPWithForceWeights) {
  test::DistributionCase c = test::makeSmallCase(12, 40, 4);
  DistributionProblem ws = c.problem;
  ws.max_force_N = Eigen::VectorXd::LinSpaced(c.nl(), 200, 2000);
  ws.a_tau = Eigen::VectorXd::LinSpaced(c.ng(), 0.5, 2.0);
  ws.w_residual = 3e2;
  DistributionProblem qp = ws;
  qp.a_f = ws.max_force_N.array().square().inverse().matrix();
  qp.nominal_tension_N = Eigen::VectorXd::Zero(c.nl());
  qp.w_QP = ws.w_residual;
  const SparseMatrixRM J = c.jacobian(13);
  const Eigen::VectorXd tau = -(J.transpose() * test::randomTensions(c.problem, 14, 300)) +
                              test::randomTorques(c.ng(), 15, 5.0);  // partly unreachable
  std::vector<DistributionResult> r;
  for (DS s : {DS::ActiveSet, DS::Ipopt}) {
    r.push_back(ForceDistributor(ws, DF::WeightedSquares, s).solve(J, tau));
    r.push_back(ForceDistributor(qp, DF::RelaxedQP, s).solve(J, tau));
  }
  for (const DistributionResult& x : r)
    ASSERT_EQ(x.status.code, StatusCode::Ok) << x.status.message;
  const DistributionResult& ref = r[0];  // active set, weighted squares
  EXPECT_LE(ref.kkt_residual, 1e-9);
  EXPECT_GT(ref.at_bound, 0);               // the bounds matter
  EXPECT_GT(ref.torque_residual_sq, 1e-6);  // and so does the relaxation
  for (size_t k = 1; k < r.size(); ++k) {
    SCOPED_TRACE("solve " + std::to_string(k));
    EXPECT_LE(std::abs(r[k].objective - ref.objective), 1e-8 * ref.objective);
    EXPECT_LE((r[k].tension_N - ref.tension_N).cwiseAbs().maxCoeff(),
              1e-4 * (1 + ref.tension_N.cwiseAbs().maxCoeff()));
  }
  // the two active-set solves are the same arithmetic problem: equal to round-off
  EXPECT_LE((r[1].tension_N - ref.tension_N).cwiseAbs().maxCoeff(),
            1e-9 * (1 + ref.tension_N.cwiseAbs().maxCoeff()));
}

}  // namespace force_distribution_test
}  // namespace somato
