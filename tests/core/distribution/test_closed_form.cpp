// The force distributor (core/src/distribution) on small hand-made problems whose optima are
// known in closed form: three wires and a cartilage over two DOFs, no model and no Simbody.
// Each formulation's solvers are checked against the closed form, not against each other.
#include <somato/core/distribution/force_distribution.h>

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>

namespace somato {
namespace closed_form_test {

using DF = DistributionFormulation;
using DS = DistributionSolver;

// J (m/rad): three pull-only wires and one free-sign path (cartilage) over two rotations.
Eigen::MatrixXd denseJ() {
  Eigen::MatrixXd J(4, 2);
  J << -0.050, 0.020,  //
      -0.030, -0.040,  //
      -0.010, 0.040,   //
      0.010, -0.030;
  return J;
}

SparseMatrixRM sparse(const Eigen::MatrixXd& J) { return J.sparseView(); }

DistributionProblem problem(int nl) {
  DistributionProblem p;
  p.kind.assign(nl, PathKind::PullOnly);
  p.kind.back() = PathKind::FreeSign;
  return p;
}

// Joint torques produced by known tensions: tau = -J^T T.
Eigen::VectorXd torquesOf(const Eigen::MatrixXd& J, const Eigen::Vector4d& T) {
  return -J.transpose() * T;
}

double relError(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).lpNorm<Eigen::Infinity>() / std::max(1.0, b.lpNorm<Eigen::Infinity>());
}

TEST(DistributionClosedForm, RelaxedQpInteriorOptimum) {
  // min sum (T - T_s)^2 + w |tau + J^T T|^2: with no bound active the optimum solves
  // (I + w J J^T) T = T_s - w J tau.
  const Eigen::MatrixXd J = denseJ();
  DistributionProblem p = problem(4);
  p.w_QP = 1e4;
  // Nominal tensions near tensions that produce tau exactly: the optimum stays near them.
  const Eigen::Vector4d T_exact(300, 200, 150, -50);
  p.nominal_tension_N = T_exact + Eigen::Vector4d(20, -10, 10, 10);
  const Eigen::VectorXd tau = torquesOf(J, T_exact);
  const Eigen::MatrixXd H = Eigen::MatrixXd::Identity(4, 4) + p.w_QP * J * J.transpose();
  const Eigen::VectorXd expected = H.ldlt().solve(p.nominal_tension_N - p.w_QP * J * tau);
  ASSERT_GT(expected.head(3).minCoeff(), 1.0) << "no bound may be active: " << expected;
  for (DS s : {DS::ActiveSet, DS::Ipopt}) {
    SCOPED_TRACE(toString(s));
    ForceDistributor d(p, DF::RelaxedQP, s);
    const DistributionResult& r = d.solve(sparse(J), tau);
    ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.str();
    EXPECT_LT(relError(r.tension_N, expected), s == DS::ActiveSet ? 1e-12 : 1e-7)
        << r.tension_N.transpose() << " vs " << expected.transpose();
    const double residual = (tau + J.transpose() * expected).squaredNorm();
    EXPECT_NEAR(r.torque_residual_sq, residual, 1e-6 * residual + 1e-12);
    EXPECT_NEAR(r.objective, (expected - p.nominal_tension_N).squaredNorm() + p.w_QP * residual,
                1e-8 * r.objective);
  }
}

TEST(DistributionClosedForm, RelaxedQpWireAtItsBound) {
  // A torque that wire 0 would have to push for: it goes slack (T_0 = 0) and the others solve
  // the reduced problem; at T_0 = 0 the objective's gradient must point into T_0 > 0.
  const Eigen::MatrixXd J = denseJ();
  DistributionProblem p = problem(4);
  p.w_QP = 1e4;
  // tau: what tensions (0, 300, 300, 0) produce, plus what wire 0 would give by pushing 100 N.
  p.nominal_tension_N = Eigen::Vector4d(0, 300, 300, 0);
  const Eigen::VectorXd tau = torquesOf(J, Eigen::Vector4d(-100, 300, 300, 0));
  const Eigen::MatrixXd Jr = J.bottomRows(3);
  const Eigen::MatrixXd Hr = Eigen::MatrixXd::Identity(3, 3) + p.w_QP * Jr * Jr.transpose();
  Eigen::VectorXd expected(4);
  expected << 0, Hr.ldlt().solve(p.nominal_tension_N.tail(3) - p.w_QP * Jr * tau);
  ASSERT_GT(expected.segment(1, 2).minCoeff(), 1.0) << expected;
  const double grad0 = 2 * p.w_QP * J.row(0).dot(tau + J.transpose() * expected);
  ASSERT_GT(grad0, 0) << "T_0 = 0 must be optimal";
  for (DS s : {DS::ActiveSet, DS::Ipopt}) {
    SCOPED_TRACE(toString(s));
    ForceDistributor d(p, DF::RelaxedQP, s);
    const DistributionResult& r = d.solve(sparse(J), tau);
    ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.str();
    EXPECT_LT(relError(r.tension_N, expected), s == DS::ActiveSet ? 1e-12 : 1e-6)
        << r.tension_N.transpose() << " vs " << expected.transpose();
    EXPECT_EQ(r.at_bound, 1);
  }
}

TEST(DistributionClosedForm, ExactQpIsTheLeastSquaresTensionOnTheConstraint) {
  // min 1/2 |T - T_s|^2 s.t. J^T T = -tau: T = T_s - J (J^T J)^-1 (J^T T_s + tau).
  const Eigen::MatrixXd J = denseJ();
  DistributionProblem p = problem(4);
  p.nominal_tension_N = Eigen::Vector4d(200, 200, 200, 0);
  const Eigen::VectorXd tau = torquesOf(J, Eigen::Vector4d(250, 180, 220, 10));
  const Eigen::MatrixXd JtJ = J.transpose() * J;
  const Eigen::VectorXd expected =
      p.nominal_tension_N - J * JtJ.ldlt().solve(J.transpose() * p.nominal_tension_N + tau);
  ASSERT_GT(expected.head(3).minCoeff(), 1.0) << expected;
  ForceDistributor d(p, DF::ExactQP, DS::Ipopt);
  const DistributionResult& r = d.solve(sparse(J), tau);
  ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.str();
  EXPECT_LT(relError(r.tension_N, expected), 1e-7) << r.tension_N.transpose();
  EXPECT_LT(std::sqrt(r.torque_residual_sq), 1e-7 * tau.norm());
}

TEST(DistributionClosedForm, ExactFormsReportInfeasibleTorques) {
  // One wire pulling one way cannot produce the opposite torque: no admissible T exists.
  Eigen::MatrixXd J(1, 1);
  J << -0.05;
  DistributionProblem p;
  p.kind = {PathKind::PullOnly};
  const Eigen::VectorXd tau = Eigen::VectorXd::Constant(1, -10.0);  // needs T = -200 N
  for (auto [f, s] : {std::pair{DF::ExactQP, DS::Ipopt}, std::pair{DF::ExactLP, DS::Glpk},
                      std::pair{DF::ExactLP, DS::Ipopt}}) {
    SCOPED_TRACE(std::string(toString(f)) + " " + toString(s));
    ForceDistributor d(p, f, s);
    const DistributionResult& r = d.solve(sparse(J), tau);
    EXPECT_EQ(r.status.code, StatusCode::Infeasible) << r.status.str();
    EXPECT_FALSE(r.status.message.empty());
  }
  // The relaxed form always has a solution: the wire stays slack and the residual takes tau.
  ForceDistributor relaxed(p, DF::RelaxedQP, DS::ActiveSet);
  const DistributionResult& r = relaxed.solve(sparse(J), tau);
  ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.str();
  EXPECT_EQ(r.tension_N[0], 0.0);
  EXPECT_DOUBLE_EQ(r.torque_residual_sq, 100.0);
}

TEST(DistributionClosedForm, WeightedSquaresScalesWithMaxForce) {
  // min sum (T_i / F_i)^2 + w |tau + J^T T|^2 with no bound active:
  // (F^-2 + w J J^T) T = -w J tau.
  const Eigen::MatrixXd J = denseJ();
  DistributionProblem p = problem(4);
  p.max_force_N = Eigen::Vector4d(1500, 800, 1200, 3000);
  p.w_residual = 1e2;
  // tau from tensions F^2 (J c): the weighted least-norm tensions of that torque, all pulling
  // (the three wires' gradients lie in one half-plane, J c > 0 for c below).
  const Eigen::Vector2d c(-0.006, 0.001);
  const Eigen::VectorXd tau =
      torquesOf(J, p.max_force_N.cwiseAbs2().cwiseProduct(Eigen::Vector4d(J * c)));
  Eigen::MatrixXd H = p.w_residual * J * J.transpose();
  H.diagonal() += p.max_force_N.cwiseInverse().cwiseAbs2();
  const Eigen::VectorXd expected = H.ldlt().solve(-p.w_residual * J * tau);
  ASSERT_GT(expected.head(3).minCoeff(), 1.0) << expected;
  for (DS s : {DS::ActiveSet, DS::Ipopt, DS::NLopt}) {
    SCOPED_TRACE(toString(s));
    ForceDistributor d(p, DF::WeightedSquares, s);
    const DistributionResult& r = d.solve(sparse(J), tau);
    ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.str();
    EXPECT_LT(relError(r.tension_N, expected), s == DS::ActiveSet ? 1e-9 : 1e-5)
        << r.tension_N.transpose() << " vs " << expected.transpose();
  }
}

TEST(DistributionClosedForm, MinMaxSharesEqualActivation) {
  // Two identical wires in parallel over one DOF: min s with T_i / F <= s and the torque met
  // (weight on the residual large) gives T_0 = T_1 = tau / (2 r), activation tau / (2 r F).
  Eigen::MatrixXd J(2, 1);
  J << -0.04, -0.04;
  DistributionProblem p;
  p.kind = {PathKind::PullOnly, PathKind::PullOnly};
  p.max_force_N = Eigen::Vector2d(1000, 1000);
  p.w_residual = 1e6;
  const Eigen::VectorXd tau = Eigen::VectorXd::Constant(1, 20.0);  // 20 N m = 2 x 250 N x 0.04 m
  for (DS s : {DS::Ipopt, DS::NLopt}) {
    SCOPED_TRACE(toString(s));
    ForceDistributor d(p, DF::MinMax, s);
    const DistributionResult& r = d.solve(sparse(J), tau);
    ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.str();
    // The residual weight trades 1/F per unit activation against w r^2: the optimum leaves a
    // residual of 1 / (2 w J_sum F) (tiny), so both tensions sit within 1e-4 N of 250 N.
    EXPECT_NEAR(r.tension_N[0], 250.0, 1e-3);
    EXPECT_NEAR(r.tension_N[1], 250.0, 1e-3);
  }
}

TEST(DistributionClosedForm, FrameMaxForcesReplaceTheProblemsAndTheirBounds) {
  // The same closed form as WeightedSquaresScalesWithMaxForce, but the problem holds other
  // F_max and the frame gives the right ones (a muscle's capacity of the frame): the solution
  // is the closed form of the frame's F_max; with a frame upper bound below it, the wire sits
  // on the bound; a bad frame vector is InvalidInput naming the path.
  const Eigen::MatrixXd J = denseJ();
  DistributionProblem p = problem(4);
  p.max_force_N = Eigen::Vector4d(500, 500, 500, 500);
  p.w_residual = 1e2;
  const Eigen::Vector4d F(1500, 800, 1200, 3000);
  const Eigen::Vector2d c(-0.006, 0.001);
  const Eigen::VectorXd tau = torquesOf(J, F.cwiseAbs2().cwiseProduct(Eigen::Vector4d(J * c)));
  Eigen::MatrixXd H = p.w_residual * J * J.transpose();
  H.diagonal() += F.cwiseInverse().cwiseAbs2();
  const Eigen::VectorXd expected = H.ldlt().solve(-p.w_residual * J * tau);
  DistributionFrame frame;
  frame.max_force_N = F;
  for (DS s : {DS::ActiveSet, DS::Ipopt}) {
    SCOPED_TRACE(toString(s));
    ForceDistributor d(p, DF::WeightedSquares, s);
    const DistributionResult& r = d.solve(sparse(J), tau, frame);
    ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.str();
    EXPECT_LT(relError(r.tension_N, expected), s == DS::ActiveSet ? 1e-9 : 1e-5);
    // the metrics see the frame's normalisers too
    const double x2 = r.tension_N.cwiseQuotient(F).squaredNorm();
    EXPECT_NEAR(r.objective, x2 + p.w_residual * r.torque_residual_sq, 1e-8 * r.objective);
  }
  // the frame's capacity as an upper bound: wire 0 held at it
  DistributionFrame bounded = frame;
  bounded.upper_tension_N = Eigen::Vector4d(0.5 * expected[0], 1e9, 1e9, 1e9);
  ForceDistributor d(p, DF::WeightedSquares, DS::ActiveSet);
  const DistributionResult& r = d.solve(sparse(J), tau, bounded);
  ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.str();
  EXPECT_NEAR(r.tension_N[0], 0.5 * expected[0], 1e-9 * expected[0]);
  EXPECT_EQ(r.at_upper, 1);
  DistributionFrame bad = frame;
  bad.max_force_N[2] = 0;
  const DistributionResult& rb = d.solve(sparse(J), tau, bad);
  EXPECT_EQ(rb.status.code, StatusCode::InvalidInput);
  EXPECT_NE(rb.status.message.find("path 2"), std::string::npos) << rb.status.message;
  bad.max_force_N.resize(3);
  EXPECT_EQ(d.solve(sparse(J), tau, bad).status.code, StatusCode::InvalidInput);
}

}  // namespace closed_form_test
}  // namespace somato
