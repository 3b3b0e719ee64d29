// Force distribution: problem checks, metrics and the per-frame driver (docs/method.md section 5).
// The solvers live in backends/ (ipopt.cpp, glpk.cpp, nlopt.cpp, active_set.cpp).
#include <somato/core/distribution/force_distribution.h>

#include "distribution/backends/backend.h"

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace somato {

namespace {

bool allFinite(const Eigen::VectorXd& v) { return v.allFinite(); }

std::string frameLabel(const DistributionFrame& frame) {
  std::ostringstream s;
  if (frame.index >= 0)
    s << "frame " << frame.index << " (t = " << frame.time_s << " s)";
  else
    s << "t = " << frame.time_s << " s";
  return s.str();
}

constexpr double kInfinity = std::numeric_limits<double>::infinity();

void checkVector(const Eigen::VectorXd& v, int n, const char* field, bool positive,
                 bool allow_empty = true) {
  if (v.size() == 0 && allow_empty) return;
  if (v.size() != n) {
    std::ostringstream s;
    s << "DistributionProblem::" << field << " has " << v.size() << " entries, expected " << n;
    throw std::invalid_argument(s.str());
  }
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i]) || (positive ? v[i] <= 0 : v[i] < 0)) {
      std::ostringstream s;
      s << "DistributionProblem::" << field << "[" << i << "] = " << v[i] << " must be "
        << (positive ? "finite and > 0" : "finite and >= 0");
      throw std::invalid_argument(s.str());
    }
  }
}

}  // namespace

bool isSupported(DistributionFormulation f, DistributionSolver s) {
  using F = DistributionFormulation;
  switch (s) {
    case DistributionSolver::Ipopt:
      return true;
    case DistributionSolver::Glpk:
      return f == F::ExactLP || f == F::RelaxedLP;
    case DistributionSolver::NLopt:
      return f == F::WeightedSquares || f == F::WeightedCubes || f == F::MinMax;
    case DistributionSolver::ActiveSet:
      return f == F::RelaxedQP || f == F::WeightedSquares || f == F::WeightedCubes ||
             f == F::MinMax;
  }
  return false;
}

bool isSupported(const DistributionProblem& problem, DistributionFormulation f,
                 DistributionSolver s, std::string* why) {
  auto no = [&](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  if (!isSupported(f, s))
    return no(std::string("solver ") + toString(s) + " does not implement formulation " +
              toString(f));
  bool upper = false, hard = false;
  for (Eigen::Index i = 0; i < problem.upper_tension_N.size(); ++i)
    upper = upper || std::isfinite(problem.upper_tension_N[i]);
  for (Eigen::Index j = 0; j < problem.a_tau.size(); ++j)
    hard = hard || std::isinf(problem.a_tau[j]);
  const bool exact = f == DistributionFormulation::ExactQP || f == DistributionFormulation::ExactLP;
  if (s == DistributionSolver::Glpk && upper)
    return no("solver glpk does not implement upper tension bounds (use ipopt)");
  if (s == DistributionSolver::Glpk && hard && !exact)
    return no("solver glpk does not implement hard rows (a_tau = inf) in " +
              std::string(toString(f)) + " (use ipopt)");
  if (s == DistributionSolver::NLopt && hard)
    return no("solver nlopt does not implement hard rows (a_tau = inf; use active-set or ipopt)");
  return true;
}

const char* toString(DistributionFormulation f) {
  switch (f) {
    case DistributionFormulation::ExactQP:
      return "exact-qp";
    case DistributionFormulation::ExactLP:
      return "exact-lp";
    case DistributionFormulation::RelaxedLP:
      return "relaxed-lp";
    case DistributionFormulation::RelaxedQP:
      return "relaxed-qp";
    case DistributionFormulation::WeightedSquares:
      return "weighted-squares";
    case DistributionFormulation::WeightedCubes:
      return "weighted-cubes";
    case DistributionFormulation::MinMax:
      return "min-max";
  }
  return "?";
}

const char* toString(DistributionSolver s) {
  switch (s) {
    case DistributionSolver::Ipopt:
      return "ipopt";
    case DistributionSolver::Glpk:
      return "glpk";
    case DistributionSolver::NLopt:
      return "nlopt";
    case DistributionSolver::ActiveSet:
      return "active-set";
  }
  return "?";
}

DistributionFormulation parseFormulation(const std::string& text) {
  for (auto f : {DistributionFormulation::ExactQP, DistributionFormulation::ExactLP,
                 DistributionFormulation::RelaxedLP, DistributionFormulation::RelaxedQP,
                 DistributionFormulation::WeightedSquares, DistributionFormulation::WeightedCubes,
                 DistributionFormulation::MinMax})
    if (text == toString(f)) return f;
  if (text == "qp") return DistributionFormulation::RelaxedQP;
  if (text == "lp") return DistributionFormulation::RelaxedLP;
  throw std::invalid_argument("unknown force-distribution formulation '" + text +
                              "' (expected exact-qp, exact-lp, relaxed-lp, relaxed-qp, "
                              "weighted-squares, weighted-cubes, min-max, qp or lp)");
}

DistributionSolver parseSolver(const std::string& text) {
  for (auto s : {DistributionSolver::Ipopt, DistributionSolver::Glpk, DistributionSolver::NLopt,
                 DistributionSolver::ActiveSet})
    if (text == toString(s)) return s;
  throw std::invalid_argument("unknown force-distribution solver '" + text +
                              "' (expected ipopt, glpk, nlopt or active-set)");
}

DistributionProblem makeDistributionProblem(const Model& model, double default_max_force_N) {
  if (!(default_max_force_N > 0) || !std::isfinite(default_max_force_N))
    throw std::invalid_argument("makeDistributionProblem: default_max_force_N must be > 0");
  DistributionProblem p;
  const int nw = static_cast<int>(model.wires.size());
  const int nl = nw + static_cast<int>(model.cartilages.size());
  p.kind.assign(nl, PathKind::FreeSign);
  p.names.resize(nl);
  p.max_force_N = Eigen::VectorXd::Constant(nl, default_max_force_N);
  for (int i = 0; i < nw; ++i) {
    p.kind[i] = PathKind::PullOnly;
    p.names[i] = model.wires[i].name;
    if (model.wires[i].max_isometric_force_N && *model.wires[i].max_isometric_force_N > 0)
      p.max_force_N[i] = *model.wires[i].max_isometric_force_N;
  }
  for (int k = nw; k < nl; ++k) p.names[k] = model.cartilages[k - nw].name;
  return p;
}

namespace distribution {

void leastSquaresForm(DistributionFormulation f, const FrameProblem& p, Eigen::VectorXd& h,
                      Eigen::VectorXd& c, double& w) {
  if (f == DistributionFormulation::RelaxedQP) {
    h = *p.a_f;
    w = p.w_QP;
  } else {  // WeightedSquares: a_f ((T - T_s) / F_max)^2
    h = (p.a_f->array() / p.F_max->array().square()).matrix();
    w = p.w_residual;
  }
  c = *p.T_s;
}

FrameMetrics frameMetrics(DistributionFormulation f, const FrameProblem& p,
                          const Eigen::VectorXd& T, const Eigen::VectorXd* rho_in) {
  using DF = DistributionFormulation;
  const SparseMatrixRM& J = *p.J;
  const int nl = p.nl(), ng = p.ng();
  const Eigen::VectorXd& a = *p.a_f;
  const Eigen::VectorXd& Ts = *p.T_s;
  const Eigen::VectorXd& F = *p.F_max;
  const Eigen::VectorXd& b = *p.a_tau;
  const Eigen::VectorXd& up = *p.upper;
  const std::vector<char>& crit = *p.criterion;
  const std::vector<char>& hard = *p.hard;
  // r in long double (a small difference of large torques)
  std::vector<long double> rl(ng, 0.0L);
  for (int i = 0; i < nl; ++i)
    for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
      rl[it.col()] += static_cast<long double>(it.value()) * T[i];
  for (int j = 0; j < ng; ++j) rl[j] += (*p.tau)[j];
  double rb2 = 0, rb1 = 0;
  for (int j = 0; j < ng; ++j) {
    const double r = static_cast<double>(rl[j]);
    rb2 += b[j] * r * r;
    rb1 += b[j] * std::abs(r);
  }
  const Eigen::VectorXd dT = T - Ts;
  const Eigen::ArrayXd x = dT.array() / F.array();
  double s_max = 0, crit_sq = 0, dev_sq = 0, crit_cube = 0;
  for (int i = 0; i < nl; ++i) {
    if (crit[i]) {
      s_max = std::max(s_max, std::abs(x[i]));
      crit_sq += a[i] * x[i] * x[i];
      crit_cube += a[i] * std::abs(x[i]) * x[i] * x[i];
    } else {
      dev_sq += a[i] * x[i] * x[i];
    }
  }
  FrameMetrics m;
  double eps_mm = 0;
  for (int i = 0; i < nl; ++i)
    if (crit[i]) eps_mm += x[i] * x[i];
  switch (f) {
    case DF::ExactQP:
      m.objective = 0.5 * (a.array() * dT.array().square()).sum();
      break;
    case DF::ExactLP:
      m.objective = (a.array() * dT.array().abs()).sum();
      break;
    case DF::RelaxedLP:
      m.objective = (a.array() * dT.array().abs()).sum() + p.w_LP * rb1;
      break;
    case DF::RelaxedQP:
      m.objective = (a.array() * dT.array().square()).sum() + p.w_QP * rb2;
      break;
    case DF::WeightedSquares:
      m.objective = crit_sq + dev_sq + p.w_residual * rb2;
      break;
    case DF::WeightedCubes:
      m.objective = crit_cube + dev_sq + p.w_residual * rb2;
      break;
    case DF::MinMax:
      m.objective = s_max + p.minmax_quadratic * eps_mm + dev_sq + p.w_residual * rb2;
      break;
  }
  if (f == DF::ExactQP || f == DF::ExactLP || f == DF::RelaxedLP) return m;
  // gradient g = phi'(T) + J rho, rho = 2 w b r (penalised rows) or the multiplier (hard rows)
  const double w = f == DF::RelaxedQP ? p.w_QP : p.w_residual;
  Eigen::VectorXd dphi(nl), d2phi(nl);
  for (int i = 0; i < nl; ++i) {
    const double Fi2 = F[i] * F[i];
    if (f == DF::RelaxedQP) {
      dphi[i] = 2 * a[i] * dT[i];
      d2phi[i] = 2 * a[i];
    } else if (!crit[i] || f == DF::WeightedSquares) {
      dphi[i] = 2 * a[i] * x[i] / F[i];
      d2phi[i] = 2 * a[i] / Fi2;
    } else if (f == DF::WeightedCubes) {
      dphi[i] = 3 * a[i] * x[i] * std::abs(x[i]) / F[i];
      d2phi[i] = 6 * a[i] * std::abs(x[i]) / Fi2;
    } else {  // MinMax criterion path: the eps quadratic (the s-bound multipliers below)
      dphi[i] = 2 * p.minmax_quadratic * x[i] / F[i];
      d2phi[i] = 2 * p.minmax_quadratic / Fi2;
    }
  }
  std::vector<long double> rho(ng);
  for (int j = 0; j < ng; ++j) rho[j] = hard[j] ? 0.0L : rl[j] * (2.0L * w * b[j]);
  auto gradient = [&](Eigen::VectorXd& g, Eigen::VectorXd* dres) {
    for (int i = 0; i < nl; ++i) {
      long double sum = 0;
      for (SparseMatrixRM::InnerIterator it(J, i); it; ++it) sum += it.value() * rho[it.col()];
      if (dres) (*dres)[i] = static_cast<double>(sum);
      g[i] = static_cast<double>(sum + dphi[i]);
    }
  };
  Eigen::VectorXd g(nl), dres(nl);
  gradient(g, &dres);
  const double tmax = T.size() ? T.cwiseAbs().maxCoeff() : 0.0;
  const double s_opt = std::max(0.0, s_max);
  auto onS = [&](int i) {  // MinMax: criterion path at its s-bound
    return f == DF::MinMax && crit[i] && std::abs(x[i]) >= s_opt - 1e-9 * (1 + s_opt);
  };
  const double lo_tol = 1e-9 * (1 + tmax);
  auto lower = [&](int i) { return lowerBound(p, i); };
  if (p.has_hard) {
    if (rho_in && rho_in->size() == ng) {
      for (int j = 0; j < ng; ++j)
        if (hard[j]) rho[j] = (*rho_in)[j];
    } else {
      // least-squares multipliers from the paths strictly inside their bounds
      std::vector<int> H, inner;
      std::vector<int> col(ng, -1);
      for (int j = 0; j < ng; ++j)
        if (hard[j]) {
          col[j] = static_cast<int>(H.size());
          H.push_back(j);
        }
      for (int i = 0; i < nl; ++i)
        if (T[i] > lower(i) + lo_tol && T[i] < up[i] - lo_tol && !onS(i)) inner.push_back(i);
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(inner.size()),
                                                static_cast<Eigen::Index>(H.size()));
      Eigen::VectorXd rhs(static_cast<Eigen::Index>(inner.size()));
      for (size_t k = 0; k < inner.size(); ++k) {
        for (SparseMatrixRM::InnerIterator it(J, inner[k]); it; ++it)
          if (col[it.col()] >= 0) A(static_cast<Eigen::Index>(k), col[it.col()]) = it.value();
        rhs[static_cast<Eigen::Index>(k)] = -g[inner[k]];
      }
      if (!H.empty() && !inner.empty()) {
        const Eigen::VectorXd lam = A.colPivHouseholderQr().solve(rhs);
        for (size_t k = 0; k < H.size(); ++k) rho[H[k]] = lam[static_cast<Eigen::Index>(k)];
      }
    }
    gradient(g, nullptr);
  }
  Eigen::VectorXd hdiag = d2phi;
  for (int i = 0; i < nl; ++i)
    for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
      hdiag[i] += 2 * w * b[it.col()] * it.value() * it.value();
  // scale: the largest term summed into the gradient, including those of
  // 2 w J B (tau + J^T T) -- their rounding (eps H_ii |T_i|) bounds attainable accuracy
  Eigen::VectorXd u = p.tau->cwiseAbs();
  for (int i = 0; i < nl; ++i)
    for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
      u[it.col()] += std::abs(it.value() * T[i]);
  double terms = 0;
  for (int i = 0; i < nl; ++i) {
    double t = 0;
    for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
      t += std::abs(it.value()) * b[it.col()] * u[it.col()];
    terms = std::max(terms, 2 * w * t);
  }
  double dres_max = dres.size() ? dres.cwiseAbs().maxCoeff() : 0.0;
  const double scale = std::max({1.0, dphi.cwiseAbs().maxCoeff(), dres_max, terms});
  double worst = 0, mu_s = 0, mu_both = 0;
  for (int i = 0; i < nl; ++i) {
    const double lo = lower(i), hi = up[i];
    const double H = std::max(hdiag[i], 1e-9 * scale / (1 + tmax));
    double e = 0;
    if (onS(i)) {
      // at the s-bound: g_i sign(x_i) <= 0 (the bound holds the path back), multiplier
      // mu_i = -g_i sign(x_i) F_i; a path also at its own bound may split its multiplier
      const double sg = x[i] >= 0 ? 1.0 : -1.0;
      const double mu = -g[i] * sg * F[i];
      const bool own = sg > 0 ? T[i] >= hi - lo_tol : T[i] <= lo + lo_tol;
      if (own)
        mu_both += std::max(0.0, mu);
      else {
        e = std::max(0.0, -mu / F[i]);
        mu_s += mu;
      }
    } else if (g[i] > 0) {
      e = std::min(g[i], H * std::max(0.0, T[i] - lo));
    } else {
      e = std::min(-g[i], H * std::max(0.0, hi - T[i]));
    }
    e = std::max(e, H * std::max({0.0, lo - T[i], T[i] - hi}));  // feasibility
    worst = std::max(worst, e);
  }
  m.kkt = worst / scale;
  if (f == DF::MinMax) {
    // d/ds: 1 = sum of the s-bound multipliers (in [mu_s, mu_s + mu_both]); s >= 0 at s = 0
    double es = 0;
    if (s_opt <= 1e-12)
      es = std::max(0.0, mu_s - 1);
    else
      es = mu_s > 1 ? mu_s - 1 : std::max(0.0, 1 - mu_s - mu_both);
    m.kkt = std::max(m.kkt, es);
  }
  if (p.has_hard) {
    for (int j = 0; j < ng; ++j)
      if (hard[j]) m.kkt = std::max(m.kkt, std::abs(static_cast<double>(rl[j])) / (1 + u[j]));
  }
  return m;
}

/// The unknowns of a problem: one per tied group (series_with), and the frame's vectors in
/// their order. Built once per distributor; merge() forms the merged J of a frame.
struct TiedUnknowns {
  bool tied = false;
  std::vector<int> rep;     ///< unknown -> its path (the group's j)
  std::vector<int> of;      ///< path -> unknown
  std::vector<std::vector<int>> members;  ///< unknown -> its paths
  void build(const std::vector<int>& series_with, int nl) {
    tied = !series_with.empty();
    of.assign(nl, -1);
    rep.clear();
    for (int i = 0; i < nl; ++i)
      if (!tied || series_with[i] < 0) {
        of[i] = static_cast<int>(rep.size());
        rep.push_back(i);
      }
    if (tied)
      for (int i = 0; i < nl; ++i)
        if (series_with[i] >= 0) of[i] = of[series_with[i]];
    members.assign(rep.size(), {});
    for (int i = 0; i < nl; ++i) members[of[i]].push_back(i);
  }
  int count() const { return static_cast<int>(rep.size()); }
  /// Merged rows: row u = sum of its members' rows (columns sorted).
  void merge(const SparseMatrixRM& J, SparseMatrixRM& out, std::vector<double>& acc,
             std::vector<int>& cols) const {
    const int ng = static_cast<int>(J.cols()), nu = count();
    acc.assign(ng, 0.0);
    std::vector<int> outer(nu + 1, 0), inner;
    std::vector<double> values;
    std::vector<char> seen(ng, 0);
    for (int u = 0; u < nu; ++u) {
      cols.clear();
      for (int i : members[u])
        for (SparseMatrixRM::InnerIterator it(J, i); it; ++it) {
          const int c = static_cast<int>(it.col());
          if (!seen[c]) {
            seen[c] = 1;
            cols.push_back(c);
          }
          acc[c] += it.value();
        }
      std::sort(cols.begin(), cols.end());
      for (int c : cols) {
        inner.push_back(c);
        values.push_back(acc[c]);
        acc[c] = 0;
        seen[c] = 0;
      }
      outer[u + 1] = static_cast<int>(inner.size());
    }
    out.resize(nu, ng);
    out.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
    std::copy(outer.begin(), outer.end(), out.outerIndexPtr());
    std::copy(inner.begin(), inner.end(), out.innerIndexPtr());
    std::copy(values.begin(), values.end(), out.valuePtr());
  }
  template <class V>
  void gather(const V& full, V& sub) const {
    sub.resize(count());
    for (int u = 0; u < count(); ++u) sub[u] = full[rep[u]];
  }
};

/// The expanded per-frame vectors of a problem in unknown order, and the FrameProblem on them.
struct FrameVectors {
  Eigen::VectorXd T_s, a_f, F_max, upper, a_tau;
  std::vector<char> pull, criterion, hard;
  SparseMatrixRM J_merged;
  std::vector<double> acc;
  std::vector<int> cols;
  distribution::FrameProblem fp;
  /// Fills everything from full-length (N_l) vectors; J merged if tied.
  void set(const DistributionProblem& prob, const TiedUnknowns& un, const SparseMatrixRM& J,
           const Eigen::VectorXd& tau, const Eigen::VectorXd& Ts_full,
           const Eigen::VectorXd& upper_full, const Eigen::VectorXd* Fmax_full) {
    const int nl = static_cast<int>(prob.kind.size()), ng = static_cast<int>(J.cols());
    Eigen::VectorXd af = prob.a_f.size() ? prob.a_f : Eigen::VectorXd::Ones(nl);
    Eigen::VectorXd Fm = Fmax_full              ? *Fmax_full
                         : prob.max_force_N.size() ? prob.max_force_N
                                                   : Eigen::VectorXd::Ones(nl);
    std::vector<char> pl(nl), cr(nl);
    for (int i = 0; i < nl; ++i) {
      pl[i] = prob.kind[i] == PathKind::PullOnly;
      cr[i] = prob.role.empty() || prob.role[i] == PathRole::Criterion;
    }
    un.gather(af, a_f);
    un.gather(Fm, F_max);
    un.gather(Ts_full, T_s);
    un.gather(upper_full, upper);
    un.gather(pl, pull);
    un.gather(cr, criterion);
    a_tau = prob.a_tau.size() ? prob.a_tau : Eigen::VectorXd::Ones(ng);
    hard.assign(ng, 0);
    fp.has_hard = false;
    for (int j = 0; j < ng; ++j)
      if (std::isinf(a_tau[j])) {
        hard[j] = 1;
        a_tau[j] = 0;
        fp.has_hard = true;
      }
    fp.has_upper = false;
    for (Eigen::Index u = 0; u < upper.size(); ++u) fp.has_upper = fp.has_upper || upper[u] < kInfinity;
    if (un.tied) {
      un.merge(J, J_merged, acc, cols);
      fp.J = &J_merged;
    } else {
      fp.J = &J;
    }
    fp.tau = &tau;
    fp.T_s = &T_s;
    fp.a_f = &a_f;
    fp.a_tau = &a_tau;
    fp.F_max = &F_max;
    fp.pull = &pull;
    fp.upper = &upper;
    fp.criterion = &criterion;
    fp.hard = &hard;
    fp.w_LP = prob.w_LP;
    fp.w_QP = prob.w_QP;
    fp.w_residual = prob.w_residual;
    fp.minmax_quadratic = prob.minmax_quadratic;
  }
};

}  // namespace distribution

namespace {

/// Counts of slack and upper-bound paths (full length).
void boundCounts(const DistributionProblem& problem, const Eigen::VectorXd& upper,
                 const Eigen::VectorXd& T, int& at_bound, int& at_upper) {
  const double tmax = T.size() ? T.cwiseAbs().maxCoeff() : 0.0;
  at_bound = at_upper = 0;
  for (Eigen::Index i = 0; i < T.size(); ++i) {
    if (problem.kind[i] == PathKind::PullOnly && T[i] <= 1e-9 * (1 + tmax)) ++at_bound;
    if (upper.size() && std::isfinite(upper[i]) && T[i] >= upper[i] - 1e-9 * (1 + tmax))
      ++at_upper;
  }
}

}  // namespace

DistributionMetrics evaluateDistribution(const DistributionProblem& problem,
                                         DistributionFormulation f, const SparseMatrixRM& J,
                                         const Eigen::VectorXd& tau_G, const Eigen::VectorXd& T_s_N,
                                         const Eigen::VectorXd& T_N) {
  const int nl = static_cast<int>(J.rows()), ng = static_cast<int>(J.cols());
  if (static_cast<int>(problem.kind.size()) != nl || tau_G.size() != ng || T_s_N.size() != nl ||
      T_N.size() != nl)
    throw std::invalid_argument("evaluateDistribution: size mismatch (J " + std::to_string(nl) +
                                " x " + std::to_string(ng) + ")");
  if (problem.a_tau.size() && problem.a_tau.size() != ng)
    throw std::invalid_argument("evaluateDistribution: a_tau size != N_G");
  if (!problem.series_with.empty() && static_cast<int>(problem.series_with.size()) != nl)
    throw std::invalid_argument("evaluateDistribution: series_with size != N_l");
  const Eigen::VectorXd upper =
      problem.upper_tension_N.size() ? problem.upper_tension_N : Eigen::VectorXd::Constant(nl, kInfinity);
  distribution::TiedUnknowns un;
  un.build(problem.series_with, nl);
  distribution::FrameVectors fd;
  fd.set(problem, un, J, tau_G, T_s_N, upper, nullptr);
  Eigen::VectorXd Tu;
  un.gather(T_N, Tu);
  const distribution::FrameMetrics fm = distribution::frameMetrics(f, fd.fp, Tu, nullptr);
  DistributionMetrics m;
  const Eigen::VectorXd r = tau_G + J.transpose() * T_N;
  m.torque_residual_sq = r.squaredNorm();
  m.tension_deviation_sq = (T_N - T_s_N).squaredNorm();
  m.objective = fm.objective;
  m.kkt_residual = fm.kkt;
  if (un.tied) {  // a tied path must carry its partner's tension
    const double tmax = T_N.cwiseAbs().maxCoeff();
    for (int i = 0; i < nl; ++i)
      m.kkt_residual = std::max(m.kkt_residual, std::abs(T_N[i] - Tu[un.of[i]]) / (1 + tmax));
  }
  boundCounts(problem, upper, T_N, m.at_bound, m.at_upper);
  return m;
}

class ForceDistributorImpl {
 public:
  DistributionProblem problem;
  DistributionFormulation formulation;
  DistributionSolver solver;
  DistributionOptions options;
  std::unique_ptr<distribution::Backend> backend;
  DistributionResult result;
  distribution::TiedUnknowns unknowns;
  distribution::FrameVectors data;
  Eigen::VectorXd T_s, upper, T_u;  ///< full-length T_s and upper of the frame; unknowns' T
};

ForceDistributor::ForceDistributor(DistributionProblem problem, DistributionFormulation f,
                                   DistributionSolver s, DistributionOptions options)
    : impl_(std::make_unique<ForceDistributorImpl>()) {
  const int nl = static_cast<int>(problem.kind.size());
  if (nl == 0) throw std::invalid_argument("DistributionProblem::kind is empty (no paths)");
  if (!problem.names.empty() && static_cast<int>(problem.names.size()) != nl)
    throw std::invalid_argument("DistributionProblem::names has " +
                                std::to_string(problem.names.size()) + " entries, expected " +
                                std::to_string(nl));
  if (problem.nominal_tension_N.size() && !problem.nominal_tension_N.allFinite())
    throw std::invalid_argument("DistributionProblem::nominal_tension_N has a NaN or Inf");
  if (problem.nominal_tension_N.size() && problem.nominal_tension_N.size() != nl)
    throw std::invalid_argument("DistributionProblem::nominal_tension_N has " +
                                std::to_string(problem.nominal_tension_N.size()) +
                                " entries, expected " + std::to_string(nl));
  checkVector(problem.a_f, nl, "a_f", true);
  checkVector(problem.max_force_N, nl, "max_force_N", true);
  for (Eigen::Index j = 0; j < problem.a_tau.size(); ++j)
    if (std::isnan(problem.a_tau[j]) || problem.a_tau[j] < 0)
      throw std::invalid_argument("DistributionProblem::a_tau[" + std::to_string(j) + "] = " +
                                  std::to_string(problem.a_tau[j]) +
                                  " must be >= 0 (0 = ignored row, inf = hard row)");
  for (double w : {problem.w_LP, problem.w_QP, problem.w_residual})
    if (!(w > 0) || !std::isfinite(w))
      throw std::invalid_argument(
          "DistributionProblem: w_LP, w_QP and w_residual must be "
          "finite and > 0");
  if (!(problem.minmax_quadratic > 0) || !std::isfinite(problem.minmax_quadratic))
    throw std::invalid_argument("DistributionProblem::minmax_quadratic must be finite and > 0");
  if (!problem.role.empty() && static_cast<int>(problem.role.size()) != nl)
    throw std::invalid_argument("DistributionProblem::role has " +
                                std::to_string(problem.role.size()) + " entries, expected " +
                                std::to_string(nl));
  if (problem.upper_tension_N.size()) {
    if (problem.upper_tension_N.size() != nl)
      throw std::invalid_argument("DistributionProblem::upper_tension_N has " +
                                  std::to_string(problem.upper_tension_N.size()) +
                                  " entries, expected " + std::to_string(nl));
    for (int i = 0; i < nl; ++i) {
      const double u = problem.upper_tension_N[i];
      if (std::isnan(u) || u == -kInfinity ||
          (problem.kind[i] == PathKind::PullOnly && u < 0))
        throw std::invalid_argument("DistributionProblem::upper_tension_N[" + std::to_string(i) +
                                    "] = " + std::to_string(u) +
                                    " must be >= 0 on a pull-only path and not NaN or -inf");
    }
  }
  if (!problem.series_with.empty()) {
    if (static_cast<int>(problem.series_with.size()) != nl)
      throw std::invalid_argument("DistributionProblem::series_with has " +
                                  std::to_string(problem.series_with.size()) +
                                  " entries, expected " + std::to_string(nl));
    for (int i = 0; i < nl; ++i) {
      const int j = problem.series_with[i];
      if (j == -1) continue;
      if (j < 0 || j >= nl || j == i || problem.series_with[j] != -1)
        throw std::invalid_argument("DistributionProblem::series_with[" + std::to_string(i) +
                                    "] = " + std::to_string(j) +
                                    ": must be -1 or another path whose own entry is -1");
    }
  }
  {
    std::string why;
    if (!isSupported(problem, f, s, &why))
      throw std::invalid_argument("force distribution: " + why);
  }
  auto& m = *impl_;
  m.problem = std::move(problem);
  m.formulation = f;
  m.solver = s;
  m.options = options;
  m.unknowns.build(m.problem.series_with, nl);
  m.T_s =
      m.problem.nominal_tension_N.size() ? m.problem.nominal_tension_N : Eigen::VectorXd::Zero(nl);
  m.upper = m.problem.upper_tension_N.size() ? m.problem.upper_tension_N
                                             : Eigen::VectorXd::Constant(nl, kInfinity);
  switch (s) {
    case DistributionSolver::Ipopt:
      m.backend = distribution::makeIpoptBackend(f, options);
      break;
    case DistributionSolver::Glpk:
      m.backend = distribution::makeGlpkBackend(f, options);
      break;
    case DistributionSolver::NLopt:
      m.backend = distribution::makeNloptBackend(f, options);
      break;
    case DistributionSolver::ActiveSet:
      m.backend = distribution::makeActiveSetBackend(f, options);
      break;
  }
}

ForceDistributor::~ForceDistributor() = default;
ForceDistributor::ForceDistributor(ForceDistributor&&) noexcept = default;
ForceDistributor& ForceDistributor::operator=(ForceDistributor&&) noexcept = default;

const DistributionProblem& ForceDistributor::problem() const { return impl_->problem; }
DistributionFormulation ForceDistributor::formulation() const { return impl_->formulation; }
DistributionSolver ForceDistributor::solver() const { return impl_->solver; }
void ForceDistributor::resetWarmStart() { impl_->backend->reset(); }

const DistributionResult& ForceDistributor::solve(const SparseMatrixRM& J,
                                                  const Eigen::VectorXd& tau_G,
                                                  const DistributionFrame& frame) {
  auto& m = *impl_;
  auto& res = m.result;
  const auto t0 = std::chrono::steady_clock::now();
  const int nl = static_cast<int>(m.problem.kind.size());
  const int ng = static_cast<int>(J.cols());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  res.iterations = 0;
  res.status.message.clear();
  res.objective = res.torque_residual_sq = res.tension_deviation_sq = res.kkt_residual = 0;
  res.at_bound = res.at_upper = 0;
  if (res.tension_N.size() != nl) res.tension_N.setZero(nl);
  auto invalid = [&](const std::string& why) -> const DistributionResult& {
    res.status.code = StatusCode::InvalidInput;
    res.status.message = frameLabel(frame) + ": " + why;
    res.tension_N.setConstant(nan);
    res.residual.setConstant(std::max<Eigen::Index>(0, tau_G.size()), nan);
    res.objective = res.torque_residual_sq = res.tension_deviation_sq = res.kkt_residual = nan;
    res.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    m.backend->reset();
    m.T_u.resize(0);
    return res;
  };
  auto pathName = [&](int i) {
    return m.problem.names.empty() ? "path " + std::to_string(i)
                                   : "path " + std::to_string(i) + " '" + m.problem.names[i] + "'";
  };
  if (J.rows() != nl)
    return invalid("J has " + std::to_string(J.rows()) +
                   " rows, expected N_l = " + std::to_string(nl));
  if (tau_G.size() != ng)
    return invalid("tau_G has " + std::to_string(tau_G.size()) + " entries, J has " +
                   std::to_string(ng) + " columns");
  if (m.problem.a_tau.size() && m.problem.a_tau.size() != ng)
    return invalid("DistributionProblem::a_tau has " + std::to_string(m.problem.a_tau.size()) +
                   " entries, expected N_G = " + std::to_string(ng));
  for (int j = 0; j < ng; ++j)
    if (!std::isfinite(tau_G[j])) return invalid("tau_G[" + std::to_string(j) + "] is not finite");
  for (int i = 0; i < nl; ++i)
    for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
      if (!std::isfinite(it.value()))
        return invalid("J(" + std::to_string(i) + ", " + std::to_string(it.col()) +
                       ") is not finite (" + pathName(i) + ")");
  if (frame.nominal_tension_N.size()) {
    if (frame.nominal_tension_N.size() != nl)
      return invalid("DistributionFrame::nominal_tension_N has " +
                     std::to_string(frame.nominal_tension_N.size()) + " entries, expected " +
                     std::to_string(nl));
    m.T_s = frame.nominal_tension_N;
    for (int i = 0; i < nl; ++i)
      if (!std::isfinite(m.T_s[i]))
        return invalid("nominal tension of " + pathName(i) + " is not finite");
  } else if (m.problem.nominal_tension) {
    m.T_s = m.problem.nominal_tension_N.size() ? m.problem.nominal_tension_N
                                               : Eigen::VectorXd::Zero(nl);
    try {
      m.problem.nominal_tension(frame.time_s, frame.theta, frame.theta_dot, m.T_s);
    } catch (const std::exception& e) {
      return invalid(std::string("nominal-tension callback failed: ") + e.what());
    }
    if (m.T_s.size() != nl)
      return invalid("nominal-tension callback wrote " + std::to_string(m.T_s.size()) +
                     " entries, expected " + std::to_string(nl));
    for (int i = 0; i < nl; ++i)
      if (!std::isfinite(m.T_s[i]))
        return invalid("nominal tension of " + pathName(i) + " is not finite");
  } else if (m.T_s.size() != nl) {
    m.T_s = m.problem.nominal_tension_N.size() ? m.problem.nominal_tension_N
                                               : Eigen::VectorXd::Zero(nl);
  }
  const Eigen::VectorXd* upper = &m.upper;
  if (frame.upper_tension_N.size()) {
    if (frame.upper_tension_N.size() != nl)
      return invalid("DistributionFrame::upper_tension_N has " +
                     std::to_string(frame.upper_tension_N.size()) + " entries, expected " +
                     std::to_string(nl));
    for (int i = 0; i < nl; ++i) {
      const double u = frame.upper_tension_N[i];
      if (std::isnan(u) || u == -kInfinity || (m.problem.kind[i] == PathKind::PullOnly && u < 0))
        return invalid("upper tension of " + pathName(i) + " (" + std::to_string(u) +
                       ") is NaN, -inf or negative on a pull-only path");
      if (m.solver == DistributionSolver::Glpk && std::isfinite(u)) {
        res.status.code = StatusCode::Unsupported;
        res.status.message = frameLabel(frame) + ": solver glpk does not implement upper bounds";
        res.tension_N.setConstant(nan);
        res.residual.setConstant(ng, nan);
        res.objective = res.torque_residual_sq = res.tension_deviation_sq = res.kkt_residual = nan;
        return res;
      }
    }
    upper = &frame.upper_tension_N;
  }
  const Eigen::VectorXd* max_force = nullptr;
  if (frame.max_force_N.size()) {
    if (frame.max_force_N.size() != nl)
      return invalid("DistributionFrame::max_force_N has " +
                     std::to_string(frame.max_force_N.size()) + " entries, expected " +
                     std::to_string(nl));
    for (int i = 0; i < nl; ++i)
      if (!(frame.max_force_N[i] > 0) || !std::isfinite(frame.max_force_N[i]))
        return invalid("max force of " + pathName(i) + " (" +
                       std::to_string(frame.max_force_N[i]) + ") must be > 0 and finite");
    max_force = &frame.max_force_N;
  }
  m.data.set(m.problem, m.unknowns, J, tau_G, m.T_s, *upper, max_force);
  const distribution::FrameProblem& fp = m.data.fp;
  const int nu = m.unknowns.count();
  if (!m.options.warm_start) m.backend->reset();
  if (m.T_u.size() != nu || !m.T_u.allFinite()) m.T_u.setZero(nu);
  distribution::BackendResult br;
  // A warm start that ends in non-finite numbers (a factor updated into indefiniteness) is
  // retried once from a cold start (fresh factorisation, no active set carried over).
  for (int attempt = 0; attempt < 2; ++attempt) {
    try {
      br = m.backend->solve(fp, m.T_u);
    } catch (const std::exception& e) {
      br = distribution::BackendResult{};
      br.status.code = StatusCode::NumericalFailure;
      br.status.message = std::string("solver threw: ") + e.what();
    }
    const bool finite = m.T_u.size() == nu && m.T_u.allFinite();
    if (finite && br.status.code != StatusCode::NumericalFailure) break;
    m.backend->reset();
    if (attempt == 0) m.T_u.setZero(nu);
  }
  res.status = br.status;
  res.iterations = br.iterations;
  if (!br.status.message.empty()) res.status.message = frameLabel(frame) + ": " + br.status.message;
  if (m.T_u.size() == nu && m.T_u.allFinite()) {
    for (int i = 0; i < nl; ++i) res.tension_N[i] = m.T_u[m.unknowns.of[i]];
    using DF = DistributionFormulation;
    const bool ours = m.formulation == DF::RelaxedQP || m.formulation == DF::WeightedSquares ||
                      m.formulation == DF::WeightedCubes ||
                      (m.formulation == DF::MinMax && m.solver == DistributionSolver::ActiveSet);
    const distribution::FrameMetrics fm = distribution::frameMetrics(
        m.formulation, fp, m.T_u, br.row_multiplier.size() == ng ? &br.row_multiplier : nullptr);
    res.objective = fm.objective;
    res.kkt_residual = ours ? fm.kkt : br.solver_kkt;
    res.residual.noalias() = J.transpose() * res.tension_N;
    res.residual += tau_G;
    res.torque_residual_sq = res.residual.squaredNorm();
    res.tension_deviation_sq = (res.tension_N - m.T_s).squaredNorm();
    boundCounts(m.problem, *upper, res.tension_N, res.at_bound, res.at_upper);
    // hard rows must balance (r_j = 0): else the frame is infeasible, whatever the solver says
    if (fp.has_hard && res.status.code == StatusCode::Ok) {
      const double tol = 1e-8 * (1 + tau_G.norm());
      int worst = -1;
      for (int j = 0; j < ng; ++j)
        if ((*fp.hard)[j] && std::abs(res.residual[j]) > tol &&
            (worst < 0 || std::abs(res.residual[j]) > std::abs(res.residual[worst])))
          worst = j;
      if (worst >= 0) {
        res.status.code = StatusCode::Infeasible;
        std::ostringstream s;
        s << frameLabel(frame) << ": hard row " << worst << " cannot be balanced by the paths"
          << " within their bounds (|r| = " << std::abs(res.residual[worst]) << ", tolerance "
          << tol << ")";
        if (!res.status.message.empty()) s << "; " << res.status.message;
        res.status.message = s.str();
      }
    }
  } else {
    res.tension_N.setConstant(nl, nan);
    res.residual.setConstant(ng, nan);
    res.objective = res.torque_residual_sq = res.tension_deviation_sq = res.kkt_residual = nan;
    if (res.status.code == StatusCode::Ok) {
      res.status.code = StatusCode::NumericalFailure;
      res.status.message = frameLabel(frame) + ": solver returned non-finite tensions";
    }
  }
  if (!allFinite(res.tension_N)) {
    m.backend->reset();
    m.T_u.resize(0);
  }
  res.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace somato
