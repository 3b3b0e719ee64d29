// core/src/distribution/backends/backend.h -- private: the per-frame data every force-distribution
// backend sees, and the backend interface (one implementation per solver: ipopt.cpp, glpk.cpp,
// nlopt.cpp, active_set.cpp).
#pragma once

#include <somato/core/distribution/force_distribution.h>

#include <memory>
#include <string>

namespace somato::distribution {

/// One frame's problem, all vectors expanded (no empty defaults), somato sign (T >= 0 pull,
/// r = tau + J^T T).
struct FrameProblem {
  const SparseMatrixRM* J = nullptr;        ///< N_l x N_G
  const Eigen::VectorXd* tau = nullptr;     ///< N_G
  const Eigen::VectorXd* T_s = nullptr;     ///< N_l nominal tensions
  const Eigen::VectorXd* a_f = nullptr;     ///< N_l
  const Eigen::VectorXd* a_tau = nullptr;   ///< N_G
  const Eigen::VectorXd* F_max = nullptr;   ///< N_l
  const std::vector<char>* pull = nullptr;  ///< N_l, 1 = pull-only
  double w_LP = 0, w_QP = 0, w_residual = 0;
  int nl() const { return static_cast<int>(J->rows()); }
  int ng() const { return static_cast<int>(J->cols()); }
};

/// What a backend reports; the distributor adds the metrics.
struct BackendResult {
  Status status{StatusCode::NumericalFailure, {}};  ///< message: what went wrong, if anything
  int iterations = 0;
  double solver_kkt = 0;  ///< solver's own final error (used for LP/exact/min-max forms)
};

class Backend {
 public:
  virtual ~Backend() = default;
  /// Solves into T (sized N_l; holds the previous frame's solution on entry).
  virtual BackendResult solve(const FrameProblem& problem, Eigen::VectorXd& T) = 0;
  virtual void reset() {}
};

std::unique_ptr<Backend> makeIpoptBackend(DistributionFormulation f, const DistributionOptions& o);
std::unique_ptr<Backend> makeGlpkBackend(DistributionFormulation f, const DistributionOptions& o);
std::unique_ptr<Backend> makeNloptBackend(DistributionFormulation f, const DistributionOptions& o);
std::unique_ptr<Backend> makeActiveSetBackend(DistributionFormulation f,
                                              const DistributionOptions& o);

/// The bound-constrained least-squares data of RelaxedQP / WeightedSquares:
/// min sum h_i (T_i - c_i)^2 + w sum b_j r_j^2. Writes h (N_l), c (N_l), w.
void leastSquaresForm(DistributionFormulation f, const FrameProblem& p, Eigen::VectorXd& h,
                      Eigen::VectorXd& c, double& w);

}  // namespace somato::distribution
