// Test-only helper (header only): an independent KKT check of somato's bound-constrained
// least-squares forms (RelaxedQP, WeightedSquares), evaluated densely in long double from the
// returned tensions -- not the solver's own kkt_residual. Shared by
// test_distribution_active_set.cpp and test_distribution_every_frame.cpp.
#pragma once

#include <somato/core/distribution/force_distribution.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace somato::test {

/// Independent KKT check of min sum h_i (T_i - c_i)^2 + w sum b_j r_j^2, r = tau + J^T T,
/// T_pull >= 0 (b = problem.a_tau, empty = 1; h and c per path, c in N):
/// returns the worst of stationarity on free paths, dual sign on bound paths and primal
/// infeasibility, relative to the size of the gradient's terms (dimensionless).
inline double kktError(const DistributionProblem& problem, const SparseMatrixRM& J,
                       const Eigen::VectorXd& tau, const Eigen::VectorXd& h,
                       const Eigen::VectorXd& cvec, double w, const Eigen::VectorXd& T) {
  // dense, in long double: an independent evaluation (r is a small difference of large terms)
  const Eigen::MatrixXd Jd(J);
  const int nl = static_cast<int>(problem.kind.size()), ng = static_cast<int>(J.cols());
  const Eigen::VectorXd b = problem.a_tau.size() ? problem.a_tau : Eigen::VectorXd::Ones(ng);
  std::vector<long double> r(ng);
  for (int j = 0; j < ng; ++j) {
    long double s = tau[j];
    for (int i = 0; i < nl; ++i) s += static_cast<long double>(Jd(i, j)) * T[i];
    r[j] = s * b[j];  // B r
  }
  Eigen::VectorXd g1(nl), g2(nl);
  for (int i = 0; i < nl; ++i) {
    long double s = 0;
    for (int j = 0; j < ng; ++j) s += Jd(i, j) * r[j];
    g1[i] = 2 * h[i] * (T[i] - cvec[i]);
    g2[i] = static_cast<double>(2.0L * w * s);
  }
  // relative to the largest term summed into the gradient (the terms of 2 w J (tau + J^T T)
  // included): the backward-error scale that double precision can meet
  const Eigen::MatrixXd Ja = Jd.cwiseAbs();
  const Eigen::VectorXd terms =
      2 * w * Ja * b.asDiagonal() * (tau.cwiseAbs() + Ja.transpose() * T.cwiseAbs());
  const double scale =
      std::max({1.0, g1.cwiseAbs().maxCoeff(), g2.cwiseAbs().maxCoeff(), terms.maxCoeff()});
  const double tmax = T.cwiseAbs().maxCoeff();
  double worst = 0;
  for (int i = 0; i < nl; ++i) {
    const double g = g1[i] + g2[i];
    if (problem.kind[i] == PathKind::FreeSign) {
      worst = std::max(worst, std::abs(g));
      continue;
    }
    worst = std::max(worst, std::max(0.0, -T[i]) * scale / (1 + tmax));  // feasibility
    if (T[i] > 1e-9 * (1 + tmax))
      worst = std::max(worst, std::abs(g));  // stationarity
    else
      worst = std::max(worst, std::max(0.0, -g));  // dual sign
  }
  return worst / scale;
}

}  // namespace somato::test
