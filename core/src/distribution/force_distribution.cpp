// Force distribution: problem checks, metrics and the per-frame driver (docs/method.md section 5).
// The solvers live in backends/ (ipopt.cpp, glpk.cpp, nlopt.cpp, active_set.cpp).
#include <somato/core/distribution/force_distribution.h>

#include "distribution/backends/backend.h"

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
      return f == F::RelaxedQP || f == F::WeightedSquares;
  }
  return false;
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
    c = *p.T_s;
    w = p.w_QP;
  } else {  // WeightedSquares
    h = p.F_max->array().square().inverse().matrix();
    c.setZero(p.nl());
    w = p.w_residual;
  }
}

}  // namespace distribution

DistributionMetrics evaluateDistribution(const DistributionProblem& problem,
                                         DistributionFormulation f, const SparseMatrixRM& J,
                                         const Eigen::VectorXd& tau_G, const Eigen::VectorXd& T_s_N,
                                         const Eigen::VectorXd& T_N) {
  const int nl = static_cast<int>(J.rows()), ng = static_cast<int>(J.cols());
  if (static_cast<int>(problem.kind.size()) != nl || tau_G.size() != ng || T_s_N.size() != nl ||
      T_N.size() != nl)
    throw std::invalid_argument("evaluateDistribution: size mismatch (J " + std::to_string(nl) +
                                " x " + std::to_string(ng) + ")");
  const Eigen::VectorXd a_f = problem.a_f.size() ? problem.a_f : Eigen::VectorXd::Ones(nl);
  const Eigen::VectorXd b = problem.a_tau.size() ? problem.a_tau : Eigen::VectorXd::Ones(ng);
  const Eigen::VectorXd F =
      problem.max_force_N.size() ? problem.max_force_N : Eigen::VectorXd::Ones(nl);
  if (b.size() != ng) throw std::invalid_argument("evaluateDistribution: a_tau size != N_G");
  const Eigen::VectorXd r = tau_G + J.transpose() * T_N;
  const Eigen::VectorXd dT = T_N - T_s_N;
  DistributionMetrics m;
  m.torque_residual_sq = r.squaredNorm();
  m.tension_deviation_sq = dT.squaredNorm();
  double tmax = T_N.cwiseAbs().maxCoeff();
  for (int i = 0; i < nl; ++i)
    if (problem.kind[i] == PathKind::PullOnly && T_N[i] <= 1e-9 * (1 + tmax)) ++m.at_bound;
  const double rb2 = (b.array() * r.array().square()).sum();
  using DF = DistributionFormulation;
  switch (f) {
    case DF::ExactQP:
      m.objective = 0.5 * (a_f.array() * dT.array().square()).sum();
      break;
    case DF::ExactLP:
      m.objective = (a_f.array() * dT.array().abs()).sum();
      break;
    case DF::RelaxedLP:
      m.objective = (a_f.array() * dT.array().abs()).sum() +
                    problem.w_LP * (b.array() * r.array().abs()).sum();
      break;
    case DF::RelaxedQP:
      m.objective = (a_f.array() * dT.array().square()).sum() + problem.w_QP * rb2;
      break;
    case DF::WeightedSquares:
      m.objective = (T_N.array() / F.array()).square().sum() + problem.w_residual * rb2;
      break;
    case DF::WeightedCubes:
      m.objective = (T_N.array() / F.array()).abs().cube().sum() + problem.w_residual * rb2;
      break;
    case DF::MinMax:
      m.objective =
          std::max(0.0, (T_N.array() / F.array()).abs().maxCoeff()) + problem.w_residual * rb2;
      break;
  }
  if (f == DF::RelaxedQP || f == DF::WeightedSquares || f == DF::WeightedCubes) {
    // gradient g = phi'(T) + 2 w J B r; diagonal of the Hessian H_ii; natural residual.
    const double w = f == DF::RelaxedQP ? problem.w_QP : problem.w_residual;
    Eigen::VectorXd dphi(nl), d2phi(nl);
    for (int i = 0; i < nl; ++i) {
      if (f == DF::RelaxedQP) {
        dphi[i] = 2 * a_f[i] * dT[i];
        d2phi[i] = 2 * a_f[i];
      } else if (f == DF::WeightedSquares) {
        dphi[i] = 2 * T_N[i] / (F[i] * F[i]);
        d2phi[i] = 2 / (F[i] * F[i]);
      } else {
        const double x = T_N[i] / F[i];
        dphi[i] = 3 * x * std::abs(x) / F[i];
        d2phi[i] = 6 * std::abs(x) / (F[i] * F[i]);
      }
    }
    // the residual r and J B r in long double (r is a small difference of large torques)
    std::vector<long double> rl(ng, 0.0L);
    for (int i = 0; i < nl; ++i)
      for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
        rl[it.col()] += static_cast<long double>(it.value()) * T_N[i];
    for (int j = 0; j < ng; ++j) rl[j] = (rl[j] + tau_G[j]) * (2.0L * w * b[j]);
    Eigen::VectorXd dres(nl);
    std::vector<long double> gl(nl);
    for (int i = 0; i < nl; ++i) {
      long double s = 0;
      for (SparseMatrixRM::InnerIterator it(J, i); it; ++it) s += it.value() * rl[it.col()];
      dres[i] = static_cast<double>(s);
      gl[i] = s + dphi[i];
    }
    Eigen::VectorXd hdiag = d2phi;
    for (int i = 0; i < nl; ++i)
      for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
        hdiag[i] += 2 * w * b[it.col()] * it.value() * it.value();
    // scale: the largest term summed into the gradient, including those of
    // 2 w J B (tau + J^T T) -- their rounding (eps H_ii |T_i|) bounds attainable accuracy
    Eigen::VectorXd u = tau_G.cwiseAbs();
    for (int i = 0; i < nl; ++i)
      for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
        u[it.col()] += std::abs(it.value() * T_N[i]);
    double terms = 0;
    for (int i = 0; i < nl; ++i) {
      double t = 0;
      for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
        t += std::abs(it.value()) * b[it.col()] * u[it.col()];
      terms = std::max(terms, 2 * w * t);
    }
    const double scale =
        std::max({1.0, dphi.cwiseAbs().maxCoeff(), dres.cwiseAbs().maxCoeff(), terms});
    double worst = 0;
    for (int i = 0; i < nl; ++i) {
      const double g = static_cast<double>(gl[i]);
      const double e = problem.kind[i] == PathKind::PullOnly
                           ? std::abs(std::min(hdiag[i] * T_N[i], g))
                           : std::abs(g);
      worst = std::max(worst, e);
    }
    m.kkt_residual = worst / scale;
  }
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
  Eigen::VectorXd T_s, a_f, a_tau, F_max;
  std::vector<char> pull;
};

ForceDistributor::ForceDistributor(DistributionProblem problem, DistributionFormulation f,
                                   DistributionSolver s, DistributionOptions options)
    : impl_(std::make_unique<ForceDistributorImpl>()) {
  if (!isSupported(f, s))
    throw std::invalid_argument(std::string("force distribution: solver ") + toString(s) +
                                " does not implement formulation " + toString(f));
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
  if (problem.a_tau.size())
    checkVector(problem.a_tau, static_cast<int>(problem.a_tau.size()), "a_tau", false);
  for (double w : {problem.w_LP, problem.w_QP, problem.w_residual})
    if (!(w > 0) || !std::isfinite(w))
      throw std::invalid_argument(
          "DistributionProblem: w_LP, w_QP and w_residual must be "
          "finite and > 0");
  auto& m = *impl_;
  m.problem = std::move(problem);
  m.formulation = f;
  m.solver = s;
  m.options = options;
  m.pull.resize(nl);
  for (int i = 0; i < nl; ++i) m.pull[i] = m.problem.kind[i] == PathKind::PullOnly;
  m.a_f = m.problem.a_f.size() ? m.problem.a_f : Eigen::VectorXd::Ones(nl);
  m.F_max = m.problem.max_force_N.size() ? m.problem.max_force_N : Eigen::VectorXd::Ones(nl);
  m.T_s =
      m.problem.nominal_tension_N.size() ? m.problem.nominal_tension_N : Eigen::VectorXd::Zero(nl);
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
  res.iterations = 0;
  res.status.message.clear();
  res.objective = res.torque_residual_sq = res.tension_deviation_sq = res.kkt_residual = 0;
  res.at_bound = 0;
  if (res.tension_N.size() != nl) res.tension_N.setZero(nl);
  auto invalid = [&](const std::string& why) -> const DistributionResult& {
    res.status.code = StatusCode::InvalidInput;
    res.status.message = frameLabel(frame) + ": " + why;
    res.tension_N.setConstant(std::numeric_limits<double>::quiet_NaN());
    res.objective = res.torque_residual_sq = res.tension_deviation_sq = res.kkt_residual =
        std::numeric_limits<double>::quiet_NaN();
    res.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    m.backend->reset();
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
  if (m.problem.nominal_tension) {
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
  }
  if (m.a_tau.size() != ng)
    m.a_tau = m.problem.a_tau.size() ? m.problem.a_tau : Eigen::VectorXd::Ones(ng);

  distribution::FrameProblem fp;
  fp.J = &J;
  fp.tau = &tau_G;
  fp.T_s = &m.T_s;
  fp.a_f = &m.a_f;
  fp.a_tau = &m.a_tau;
  fp.F_max = &m.F_max;
  fp.pull = &m.pull;
  fp.w_LP = m.problem.w_LP;
  fp.w_QP = m.problem.w_QP;
  fp.w_residual = m.problem.w_residual;
  if (!m.options.warm_start) m.backend->reset();
  if (!res.tension_N.allFinite()) res.tension_N.setZero(nl);
  distribution::BackendResult br;
  try {
    br = m.backend->solve(fp, res.tension_N);
  } catch (const std::exception& e) {
    br.status.code = StatusCode::NumericalFailure;
    br.status.message = std::string("solver threw: ") + e.what();
    m.backend->reset();
  }
  res.status = br.status;
  res.iterations = br.iterations;
  if (!br.status.message.empty()) res.status.message = frameLabel(frame) + ": " + br.status.message;
  if (res.tension_N.size() == nl && res.tension_N.allFinite()) {
    const DistributionMetrics met =
        evaluateDistribution(m.problem, m.formulation, J, tau_G, m.T_s, res.tension_N);
    res.objective = met.objective;
    res.torque_residual_sq = met.torque_residual_sq;
    res.tension_deviation_sq = met.tension_deviation_sq;
    res.at_bound = met.at_bound;
    using DF = DistributionFormulation;
    const bool ours = m.formulation == DF::RelaxedQP || m.formulation == DF::WeightedSquares ||
                      m.formulation == DF::WeightedCubes;
    res.kkt_residual = ours ? met.kkt_residual : br.solver_kkt;
  } else {
    res.tension_N.setConstant(nl, std::numeric_limits<double>::quiet_NaN());
    res.objective = res.torque_residual_sq = res.tension_deviation_sq = res.kkt_residual =
        std::numeric_limits<double>::quiet_NaN();
    if (res.status.code == StatusCode::Ok) {
      res.status.code = StatusCode::NumericalFailure;
      res.status.message = frameLabel(frame) + ": solver returned non-finite tensions";
    }
  }
  if (!allFinite(res.tension_N)) m.backend->reset();
  res.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace somato
