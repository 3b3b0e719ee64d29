// core/src/distribution/backends/backend.h -- private: the per-frame data every force-distribution
// backend sees, and the backend interface (one implementation per solver: ipopt.cpp, glpk.cpp,
// nlopt.cpp, active_set.cpp).
#pragma once

#include <somato/core/distribution/force_distribution.h>

#include <limits>
#include <memory>
#include <string>

namespace somato::distribution {

/// One frame's problem, all vectors expanded (no empty defaults), somato sign (T >= 0 pull,
/// r = tau + J^T T). Series ties are already merged by the distributor: the backend sees one
/// unknown per tied group (its row of J the sum of the group's rows).
struct FrameProblem {
  const SparseMatrixRM* J = nullptr;        ///< N_l x N_G
  const Eigen::VectorXd* tau = nullptr;     ///< N_G
  const Eigen::VectorXd* T_s = nullptr;     ///< N_l nominal tensions
  const Eigen::VectorXd* a_f = nullptr;     ///< N_l
  const Eigen::VectorXd* a_tau = nullptr;   ///< N_G
  const Eigen::VectorXd* F_max = nullptr;   ///< N_l
  const std::vector<char>* pull = nullptr;  ///< N_l, 1 = pull-only
  const Eigen::VectorXd* upper = nullptr;   ///< N_l upper bounds (N; +inf allowed)
  const std::vector<char>* criterion = nullptr;  ///< N_l, 1 = PathRole::Criterion
  const std::vector<char>* hard = nullptr;  ///< N_G, 1 = hard row (a_tau is 0 there)
  bool has_upper = false, has_hard = false;  ///< any finite upper bound / any hard row
  double w_LP = 0, w_QP = 0, w_residual = 0, minmax_quadratic = 0;
  int nl() const { return static_cast<int>(J->rows()); }
  int ng() const { return static_cast<int>(J->cols()); }
};

/// What a backend reports; the distributor adds the metrics.
struct BackendResult {
  Status status{StatusCode::NumericalFailure, {}};  ///< message: what went wrong, if anything
  int iterations = 0;
  double solver_kkt = 0;  ///< solver's own final error (used for LP/exact/min-max forms)
  /// N_G or empty: on hard rows the multiplier rho_j of r_j = 0 in the convention of the
  /// gradient g = phi'(T) + J rho (penalised rows: rho = 2 w a_tau r); used by the metrics.
  Eigen::VectorXd row_multiplier;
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

/// Lower bound of unknown i: 0 (pull-only) or -inf.
inline double lowerBound(const FrameProblem& p, int i) {
  return (*p.pull)[i] ? 0.0 : -std::numeric_limits<double>::infinity();
}

/// Objective and scaled KKT residual of `f` at T on the (merged) frame problem; `rho` (N_G or
/// null) the hard-row multipliers, else estimated by least squares. KKT only for RelaxedQP and
/// the criteria (MinMax: with the optimal s); 0 otherwise.
struct FrameMetrics {
  double objective = 0, kkt = 0;
};
FrameMetrics frameMetrics(DistributionFormulation f, const FrameProblem& p,
                          const Eigen::VectorXd& T, const Eigen::VectorXd* rho);

}  // namespace somato::distribution
