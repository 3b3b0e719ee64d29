// Test-only helper (header only): an independent KKT check of somato's bound-constrained
// least-squares forms (RelaxedQP, WeightedSquares), evaluated densely in long double from the
// returned tensions -- not the solver's own kkt_residual. Shared by
// test_distribution_active_set.cpp and test_distribution_every_frame.cpp.
#pragma once

#include <somato/core/distribution/force_distribution.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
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

namespace somato::test {

/// Independent dense KKT check of the criteria (WeightedSquares, WeightedCubes, MinMax) and
/// RelaxedQP with every feature of DistributionProblem: two-sided bounds (upper_tension_N),
/// roles, nominal tensions T_s (given), hard rows (a_tau = inf: multipliers recovered by
/// least squares over the unknowns strictly inside their bounds), ignored rows and series ties
/// (rows merged here; a tied path must equal its partner). Returns the worst of stationarity,
/// dual signs, MinMax's s-condition (sum of the s-multipliers = 1), bound and hard-row
/// feasibility, each relative to its scale.
inline double criterionKktError(const DistributionProblem& pr, DistributionFormulation f,
                                const SparseMatrixRM& J, const Eigen::VectorXd& tau,
                                const Eigen::VectorXd& Ts_full, const Eigen::VectorXd& T_full) {
  using DF = DistributionFormulation;
  const int nl = static_cast<int>(pr.kind.size()), ng = static_cast<int>(J.cols());
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<int> rep, of(nl, -1);
  for (int i = 0; i < nl; ++i)
    if (pr.series_with.empty() || pr.series_with[i] < 0) {
      of[i] = static_cast<int>(rep.size());
      rep.push_back(i);
    }
  for (int i = 0; i < nl; ++i)
    if (of[i] < 0) of[i] = of[pr.series_with[i]];
  const int nu = static_cast<int>(rep.size());
  const Eigen::MatrixXd Jd(J);
  Eigen::MatrixXd Jm = Eigen::MatrixXd::Zero(nu, ng);
  for (int i = 0; i < nl; ++i) Jm.row(of[i]) += Jd.row(i);
  double worst = 0;
  const double tmax = T_full.cwiseAbs().maxCoeff();
  for (int i = 0; i < nl; ++i)
    worst = std::max(worst, std::abs(T_full[i] - T_full[rep[of[i]]]) / (1 + tmax));
  const Eigen::VectorXd bfull = pr.a_tau.size() ? pr.a_tau : Eigen::VectorXd::Ones(ng);
  std::vector<char> hard(ng);
  Eigen::VectorXd b = bfull;
  for (int j = 0; j < ng; ++j) {
    hard[j] = std::isinf(bfull[j]);
    if (hard[j]) b[j] = 0;
  }
  const double w = f == DF::RelaxedQP ? pr.w_QP : pr.w_residual;
  std::vector<long double> r(ng);
  for (int j = 0; j < ng; ++j) {
    long double s = tau[j];
    for (int u = 0; u < nu; ++u) s += static_cast<long double>(Jm(u, j)) * T_full[rep[u]];
    r[j] = s;
  }
  Eigen::VectorXd T(nu), Ts(nu), F(nu), a(nu), lo(nu), up(nu), x(nu);
  std::vector<char> crit(nu);
  for (int u = 0; u < nu; ++u) {
    const int i = rep[u];
    T[u] = T_full[i];
    Ts[u] = Ts_full[i];
    F[u] = pr.max_force_N.size() ? pr.max_force_N[i] : 1.0;
    a[u] = pr.a_f.size() ? pr.a_f[i] : 1.0;
    lo[u] = pr.kind[i] == PathKind::PullOnly ? 0.0 : -inf;
    up[u] = pr.upper_tension_N.size() ? pr.upper_tension_N[i] : inf;
    crit[u] = pr.role.empty() || pr.role[i] == PathRole::Criterion;
    x[u] = (T[u] - Ts[u]) / F[u];
  }
  double s = 0;
  for (int u = 0; u < nu; ++u)
    if (crit[u]) s = std::max(s, std::abs(x[u]));
  Eigen::VectorXd g(nu), H(nu);
  for (int u = 0; u < nu; ++u) {
    double d1 = 0, d2 = 0;
    if (f == DF::RelaxedQP) {
      d1 = 2 * a[u] * (T[u] - Ts[u]);
      d2 = 2 * a[u];
    } else if (crit[u] && f == DF::WeightedCubes) {
      d1 = 3 * a[u] * x[u] * std::abs(x[u]) / F[u];
      d2 = 6 * a[u] * std::abs(x[u]) / (F[u] * F[u]);
    } else {
      const double k = crit[u] && f == DF::MinMax ? pr.minmax_quadratic : a[u];
      d1 = 2 * k * x[u] / F[u];
      d2 = 2 * k / (F[u] * F[u]);
    }
    long double sum = d1;
    double h = d2;
    for (int j = 0; j < ng; ++j) {
      sum += 2.0L * w * b[j] * Jm(u, j) * r[j];
      h += 2 * w * b[j] * Jm(u, j) * Jm(u, j);
    }
    g[u] = static_cast<double>(sum);
    H[u] = h;
  }
  const Eigen::MatrixXd Ja = Jm.cwiseAbs();
  Eigen::VectorXd absr(ng);
  for (int j = 0; j < ng; ++j) absr[j] = std::abs(tau[j]);
  absr += Ja.transpose() * T.cwiseAbs();
  const double scale = std::max(
      {1.0, g.cwiseAbs().maxCoeff(), (2 * w * Ja * b.asDiagonal() * absr).maxCoeff()});
  const double tol = 1e-9 * (1 + tmax);
  auto atS = [&](int u) {
    return f == DF::MinMax && crit[u] && std::abs(x[u]) >= s - 1e-9 * (1 + s);
  };
  // hard-row multipliers: least squares over the unknowns strictly inside their bounds
  std::vector<int> H_rows, inner;
  for (int j = 0; j < ng; ++j)
    if (hard[j]) H_rows.push_back(j);
  for (int u = 0; u < nu; ++u)
    if (T[u] > lo[u] + tol && T[u] < up[u] - tol && !atS(u)) inner.push_back(u);
  if (!H_rows.empty() && !inner.empty()) {
    Eigen::MatrixXd A(inner.size(), H_rows.size());
    Eigen::VectorXd rhs(inner.size());
    for (size_t k = 0; k < inner.size(); ++k) {
      for (size_t c = 0; c < H_rows.size(); ++c) A(k, c) = Jm(inner[k], H_rows[c]);
      rhs[k] = -g[inner[k]];
    }
    const Eigen::VectorXd lam = A.completeOrthogonalDecomposition().solve(rhs);
    for (int u = 0; u < nu; ++u)
      for (size_t c = 0; c < H_rows.size(); ++c) g[u] += Jm(u, H_rows[c]) * lam[c];
  }
  double mu_s = 0, mu_both = 0;
  for (int u = 0; u < nu; ++u) {
    double e = 0;
    if (atS(u)) {
      const double sg = x[u] >= 0 ? 1 : -1, mu = -g[u] * sg * F[u];
      const bool own = sg > 0 ? T[u] >= up[u] - tol : T[u] <= lo[u] + tol;
      if (own) {
        mu_both += std::max(0.0, mu);
      } else {
        mu_s += mu;
        e = std::max(0.0, -mu / F[u]);
      }
    } else if (T[u] <= lo[u] + tol) {
      e = std::max(0.0, -g[u]);
    } else if (T[u] >= up[u] - tol) {
      e = std::max(0.0, g[u]);
    } else {
      e = std::abs(g[u]);
    }
    e = std::max(e, H[u] * std::max({0.0, lo[u] - T[u], T[u] - up[u]}));
    worst = std::max(worst, e / scale);
  }
  if (f == DF::MinMax && s > 1e-12)
    worst = std::max(worst, mu_s > 1 ? mu_s - 1 : std::max(0.0, 1 - mu_s - mu_both));
  for (int j = 0; j < ng; ++j)
    if (hard[j]) worst = std::max(worst, std::abs(static_cast<double>(r[j])) / (1 + tau.norm()));
  return worst;
}

}  // namespace somato::test
