// somato/core/distribution/force_distribution.h -- distribute generalized forces over wires and
// cartilages (docs/method.md section 5): find path tensions T (N_l) that produce given generalized
// forces tau_G (N_G) through the length Jacobian J (N_l x N_G, core/paths/wire_kinematics.h).
//
// SIGN CONVENTION (docs/coordinates.md, docs/force-distribution.md)
//   somato:  T_i >= 0 is a pull (newtons); the paths produce tau = -J^T T.
//   paper:   f = -T, tau_G = J^T f, muscles/tendons/ligaments f <= 0 (E_mtl f <= 0).
// Every formulation below is written in somato's sign: T, T_s = -f_s, and the torque residual
//   r = tau_G + J^T T   (= tau_G - J^T f, the paper's residual; N for translations, N m for
//                        rotations).
// Pull-only paths (muscle, tendon, ligament): T_i >= 0. Free-sign paths (cartilage): T_i free,
// positive = tension (the cartilage pulls its ends together), negative = compression.
//
// Paths are bounded  lower_i <= T_i <= upper_i  with lower = 0 (pull-only) or -inf (free-sign)
// and upper = DistributionProblem::upper_tension_N (+inf by default), in every formulation.
// Per path, x_i = (T_i - T_s,i) / F_max,i (dimensionless). A path's role (PathRole) says what
// it is to the criterion: Criterion paths (muscles, contact forces) enter the criterion below;
// Deviation paths (passive tissue held near its path-law tension T_s) always enter as the
// quadratic a_f,i x_i^2.
//
// Formulations (A = diag(a_f), B = diag(a_tau), Delta = T - T_s; "pull" = pull-only paths):
//   ExactQP    (eq. 11-13)  min  1/2 sum a_f,i (T_i - T_s,i)^2   s.t.  r = 0,  lower <= T <= upper
//   ExactLP    (eq. 20-24)  min  sum a_f,i d_i   s.t. r = 0, lower <= T <= upper, -d <= Delta <= d
//   RelaxedLP  (eq. 25-30)  min  sum a_f,i d_i + w_LP sum a_tau,j e_j
//                           s.t. -e <= r <= e, lower <= T <= upper, -d <= Delta <= d  (d, e >= 0)
//   RelaxedQP  (eq. 31-32)  min  sum a_f,i (T_i - T_s,i)^2 + w_QP sum a_tau,j r_j^2
//   WeightedSquares (p=2)   min  sum a_f,i x_i^2 + w_residual sum a_tau,j r_j^2
//   WeightedCubes   (p=3)   min  sum_Criterion a_f,i |x_i|^3 + sum_Deviation a_f,i x_i^2
//                                + w_residual sum a_tau,j r_j^2
//   MinMax (AnyBody)        min  s + eps_minmax sum_Criterion x_i^2 + sum_Deviation a_f,i x_i^2
//                                + w_residual sum a_tau,j r_j^2
//                           s.t. |x_i| <= s on Criterion paths (with T_s = 0 and a pull-only
//                           path: 0 <= T_i / F_max,i <= s)
//   (all: lower <= T <= upper). eps_minmax (DistributionProblem::minmax_quadratic, default
//   1e-4) is AnyBody's small quadratic term that makes the tensions below the maximum unique.
// With a_f = 1, T_s = 0 and no upper bound the criteria are the paper's/OpenSim's forms
// sum (T/F_max)^p. The paper's choice: a_f = 1, a_tau = 1, T_s = 0, w_LP = 1e8, w_QP = 1e6.
//
// Rows of the residual (a_tau_j): a_tau_j = 0 ignores row j (a residual DOF: the root);
// a_tau_j = +infinity makes it a HARD row, r_j = 0 exactly, in every formulation (the virtual
// links' balance); else a penalty weight. A reserve actuator of optimal generalized force
// R_opt,j (N m or N) is the penalty  w a_tau,j = 1 / R_opt,j^2  (w = w_residual or w_QP): its
// cost (R_j / R_opt,j)^2 is that of a muscle at F_max, and the reserve itself is R = r =
// tau_G + J^T T (DistributionResult::residual).
// Series ties (DistributionProblem::series_with): paths in series carry one tension; a tied
// path is no unknown of its own (its row of J is added to its partner's; its own weights are
// unused and it adds no term to the objective).
// Exact forms have no solution when tau_G is outside the cone {-J^T T : lower <= T <= upper}:
// the status is then Infeasible. The relaxed forms and the criteria always have a solution,
// unless hard rows cannot be balanced (status Infeasible, tensions = the closest balance).
//
// Example:
//   DistributionProblem problem = makeDistributionProblem(model);
//   ForceDistributor fd(problem, DistributionFormulation::RelaxedQP,
//   DistributionSolver::ActiveSet); for (each frame) { const DistributionResult& r = fd.solve(J,
//   tau_G, frame); ... }
#pragma once

#include <somato/core/model/model.h>
#include <somato/core/model/status.h>
#include <somato/core/paths/path_law.h>
#include <somato/core/paths/wire_kinematics.h>

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace somato {

enum class DistributionFormulation {
  ExactQP,          ///< eq. 11-13
  ExactLP,          ///< eq. 20-24
  RelaxedLP,        ///< eq. 25-30
  RelaxedQP,        ///< eq. 31-32
  WeightedSquares,  ///< sum (T/F_max)^2 + relaxed residual (OpenSim static optimisation)
  WeightedCubes,    ///< sum |T/F_max|^3 + relaxed residual (Crowninshield-Brand)
  MinMax,           ///< max |T/F_max| + relaxed residual (AnyBody)
};

/// What a path is to the criterion (see the formulations above).
enum class PathRole {
  Criterion,  ///< muscles, contact forces: in sum a_f |x|^p, or bounded by s (MinMax)
  Deviation,  ///< passive tissue: always the quadratic a_f x^2, x = (T - T_s) / F_max
};

enum class DistributionSolver {
  Ipopt,      ///< interior point (Ipopt 3.11, MUMPS); reference for every formulation
  Glpk,       ///< GLPK (dual) simplex: ExactLP, RelaxedLP
  NLopt,      ///< NLopt SLSQP (dense): WeightedSquares, WeightedCubes, MinMax
  ActiveSet,  ///< somato's warm-started active-set solver: RelaxedQP, WeightedSquares,
              ///< WeightedCubes (Newton outer iterations), MinMax (search on s)
};

/// True if `solver` implements `formulation` (see the enum comments).
bool isSupported(DistributionFormulation formulation, DistributionSolver solver);
struct DistributionProblem;
/// True if `solver` implements `formulation` for this problem's features (upper bounds, hard
/// rows, roles, nominal tensions); else false and, if `why` is given, the reason.
bool isSupported(const DistributionProblem& problem, DistributionFormulation formulation,
                 DistributionSolver solver, std::string* why = nullptr);
const char* toString(DistributionFormulation);
const char* toString(DistributionSolver);
/// Parses "exact-qp", "exact-lp", "relaxed-lp", "relaxed-qp", "weighted-squares",
/// "weighted-cubes", "min-max" (also "qp" = relaxed-qp, "lp" = relaxed-lp); throws
/// std::invalid_argument naming the text otherwise.
DistributionFormulation parseFormulation(const std::string& text);
/// Parses "ipopt", "glpk", "nlopt", "active-set"; throws std::invalid_argument otherwise.
DistributionSolver parseSolver(const std::string& text);

/// Nominal tensions T_s (N, somato sign: T_s = -f_s) of one frame. Arguments: time t_s,
/// generalized coordinates theta (N_q, as given to solve(); may be empty), speeds theta_dot
/// (N_G; may be empty); writes T_s_N (already sized N_l, initialised with the constant
/// DistributionProblem::nominal_tension_N).
using NominalTensionCallback =
    std::function<void(double t_s, const Eigen::VectorXd& theta, const Eigen::VectorXd& theta_dot,
                       Eigen::VectorXd& T_s_N)>;

/// The constant part of a force-distribution problem (one motion). Sizes are checked by
/// ForceDistributor's constructor (std::invalid_argument naming the field).
struct DistributionProblem {
  std::vector<PathKind> kind;              ///< N_l, in J's row order (wires, then cartilages)
  std::vector<std::string> names;          ///< N_l path names for messages (may be empty)
  Eigen::VectorXd nominal_tension_N;       ///< N_l, constant T_s (N); empty = 0 (the paper)
  NominalTensionCallback nominal_tension;  ///< optional; per-frame T_s, overrides the constant
  Eigen::VectorXd a_f;                     ///< N_l per-path weights (> 0); empty = 1
  /// N_G per-DOF weights: 0 = row ignored (residual DOF), +inf = hard row (r_j = 0 exactly),
  /// else > 0 the penalty weight (a reserve of optimal force R_opt: 1 / (w R_opt^2)). Empty = 1.
  Eigen::VectorXd a_tau;
  double w_LP = 1e8;                       ///< torque-residual weight of RelaxedLP (1/N m per 1/N)
  double w_QP = 1e6;            ///< torque-residual weight of RelaxedQP (N^2 per (N m)^2)
  double w_residual = 1e2;      ///< torque-residual weight of the physiological criteria
                                ///< (per (N m)^2; a residual of 0.1 N m costs as much as
                                ///< one path at F_max)
  Eigen::VectorXd max_force_N;  ///< N_l, F_max (> 0) for the criteria; empty = 1 N
  /// N_l, what a path is to the criterion: Criterion (muscles, contact forces: in
  /// sum a_f |(T - T_s) / F_max|^p or in the min-max bound) or Deviation (passive tissue: always
  /// the quadratic a_f ((T - T_s) / F_max)^2, in every criterion form). Empty = all Criterion.
  std::vector<PathRole> role;
  /// N_l upper bounds on T (N; +inf allowed; >= 0 on pull-only paths). Empty = +inf. Applies to
  /// every formulation. A frame's DistributionFrame::upper_tension_N replaces it.
  Eigen::VectorXd upper_tension_N;
  /// N_l: -1, or the index j of the path whose tension path i carries (series: T_i = T_j,
  /// j's own entry -1). Tied paths are one unknown: the solver works with the merged row
  /// J_i + J_j; weights, bounds, role and nominal tension of the unknown are those of j; the
  /// result reports T_i = T_j. Empty = none.
  std::vector<int> series_with;
  /// eps of MinMax: weight of the small quadratic sum_Criterion ((T - T_s) / F_max)^2 that
  /// makes the tensions below the maximum unique (AnyBody's min-max has such a term). > 0.
  double minmax_quadratic = 1e-4;
};

/// Kinds and names from a model: wires PullOnly, cartilages FreeSign; F_max = a wire's
/// max_isometric_force_N, else `default_max_force_N` (cartilages too). Other fields default.
DistributionProblem makeDistributionProblem(const Model& model, double default_max_force_N = 1000);

struct DistributionOptions {
  double tolerance = 1e-10;   ///< relative optimality tolerance (Ipopt tol; the active set
                              ///< accepts KKT residual <= 10 * tolerance)
  int max_iterations = 3000;  ///< solver iterations (Ipopt) / active-set changes
  double time_limit_s = 60;   ///< per frame (Ipopt, GLPK)
  int print_level = 0;        ///< Ipopt print_level, GLPK message level (0 = silent)
  bool warm_start = true;     ///< reuse the previous frame's active set / basis
};

/// Result of one frame.
struct DistributionResult {
  /// Ok, or Infeasible (exact formulation: tau_G not reachable by admissible tensions),
  /// IterationLimit (max_iterations or time_limit_s reached; tensions = last iterate),
  /// InvalidInput (NaN/Inf or wrong size in J, tau_G or T_s; tensions NaN),
  /// NumericalFailure (the solver failed; tensions = last iterate or NaN), Unsupported
  /// (formulation/solver pair not implemented, see isSupported). The message is empty when
  /// Ok; else what went wrong (names the frame).
  Status status{StatusCode::NumericalFailure, {}};
  int iterations = 0;               ///< Ipopt iterations, GLPK simplex iterations, NLopt
                                    ///< evaluations, active set: linear solves
  double solve_time_s = 0;          ///< wall time of the solve, including problem set-up
  Eigen::VectorXd tension_N;        ///< N_l tensions T, positive = pull (paper's f = -T)
  double objective = 0;             ///< value of the formulation's objective (as written above)
  double torque_residual_sq = 0;    ///< ||tau_G + J^T T||^2 = ||tau_G - J^T f||^2 (unweighted)
  double tension_deviation_sq = 0;  ///< ||T - T_s||^2 = ||f - f_s||^2 (N^2)
  int at_bound = 0;                 ///< pull-only paths with T_i <= 1e-9 (1 + max|T|) (slack)
  int at_upper = 0;  ///< paths with T_i >= upper_i - 1e-9 (1 + max|T|) (finite upper bound)
  /// N_G, r = tau_G + J^T T on every row (N m, N): the reserves on penalised rows, the
  /// residual forces on ignored rows (a_tau = 0), ~0 on hard rows.
  Eigen::VectorXd residual;
  /// Scaled KKT residual, max of (stationarity, complementarity, primal infeasibility) in the
  /// solver-independent measure of docs/force-distribution.md; computed by somato from the
  /// returned tensions for RelaxedQP and WeightedSquares/Cubes; for the other forms the
  /// solver's own final error (Ipopt overall NLP error; GLPK: 0 at an optimal basis).
  double kkt_residual = 0;
};

/// Per-frame inputs besides J and tau_G, for the nominal-tension callback, and optional
/// per-frame overrides of the problem's vectors.
struct DistributionFrame {
  double time_s = 0;
  int index = -1;             ///< frame number, used in messages (-1: not given)
  Eigen::VectorXd theta;      ///< generalized coordinates (may be empty)
  Eigen::VectorXd theta_dot;  ///< generalized speeds N_G (may be empty)
  /// N_l nominal tensions T_s of this frame (N); empty = the problem's (constant, or the
  /// callback's). If both the callback and this vector are given, this vector wins (the
  /// callback is not called).
  Eigen::VectorXd nominal_tension_N;
  /// N_l upper bounds of this frame (N; +inf allowed); empty = the problem's upper_tension_N.
  Eigen::VectorXd upper_tension_N;
  /// N_l criterion normalisers F_max of this frame (N, > 0 and finite); empty = the problem's
  /// max_force_N. E.g. a muscle's active force capacity F_max fl fv cos(alpha) at the frame's
  /// fibre length and speed (core/paths/muscle_curves.h).
  Eigen::VectorXd max_force_N;
};

class ForceDistributorImpl;

/// Solves one formulation with one solver, frame after frame, keeping warm-start state (the
/// previous frame's active set / basis). Not thread-safe: use one per thread.
class ForceDistributor {
 public:
  /// Throws std::invalid_argument if a field of `problem` has a wrong size or value, or if
  /// isSupported(formulation, solver) is false.
  ForceDistributor(DistributionProblem problem, DistributionFormulation formulation,
                   DistributionSolver solver, DistributionOptions options = {});
  ~ForceDistributor();
  ForceDistributor(ForceDistributor&&) noexcept;
  ForceDistributor& operator=(ForceDistributor&&) noexcept;

  /// Solves one frame. J: N_l x N_G length Jacobian (m/rad, m/m); tau_G: N_G generalized
  /// forces the paths must produce (N m, N). Never throws for bad numbers: a NaN/Inf or a
  /// wrong size gives status InvalidInput with a reason. The reference stays valid until the
  /// next solve().
  const DistributionResult& solve(const SparseMatrixRM& J, const Eigen::VectorXd& tau_G,
                                  const DistributionFrame& frame = {});
  /// Forgets the warm-start state (next solve starts cold).
  void resetWarmStart();

  const DistributionProblem& problem() const;
  DistributionFormulation formulation() const;
  DistributionSolver solver() const;

 private:
  std::unique_ptr<ForceDistributorImpl> impl_;
};

/// Evaluation of a tension vector against a problem, independent of any solver (used for
/// the result metrics and by tests). T_s_N: N_l nominal tensions of the frame.
struct DistributionMetrics {
  double objective = 0, torque_residual_sq = 0, tension_deviation_sq = 0, kkt_residual = 0;
  int at_bound = 0, at_upper = 0;
};
/// Objective of `formulation` at T_N (for LPs with the optimal slacks d, e; for MinMax the
/// optimal s), the residual measures and, for RelaxedQP/WeightedSquares/WeightedCubes, the
/// scaled KKT residual (else 0). Sizes as in solve(); throws std::invalid_argument on size
/// mismatch.
DistributionMetrics evaluateDistribution(const DistributionProblem& problem,
                                         DistributionFormulation formulation,
                                         const SparseMatrixRM& J, const Eigen::VectorXd& tau_G,
                                         const Eigen::VectorXd& T_s_N, const Eigen::VectorXd& T_N);

}  // namespace somato
