// somato/plugin/kinematics/marker_ik.h -- marker-based inverse kinematics
// (docs/inverse-kinematics.md).
//
// Notation: G = ground (the lab frame of the marker file, metres); p_GM_i the model position
// of marker i (Model::markers, fixed on its body), o_i its observation in the frame.
//
// Problem, per frame: over the pose of the *solved joints* (IkOptions::joints),
//     minimise  F = sum_i w_i |p_GM_i(q) - o_i|^2  +  lambda sum_j |c_j(q) - c_ref_j|^2
// i over the markers observed in the frame (NaN observations and weight 0 are dropped, and so
// are observations exactly at (0,0,0) while other markers of the frame are elsewhere: a common
// "missing" encoding in C3D files), w_i
// the marker's weight, c_j the pose coordinates of solved joint j (rotation vector r_FM in
// rad, position p_FM in m, pin angle in rad, a custom joint's coordinates in rad or m;
// Topology::coordinate_names) and c_ref the
// reference pose (the model's default pose); the regularisation lambda (m^2 per rad^2 or per
// m^2, default 0) is not applied to joints whose parent is ground. Every other joint and
// every virtual link keeps the pose it has in the state on entry (the previous frame, i.e.
// what the caller set: virtual links stay at their parent-relative default unless the caller
// moves them); markers do not observe virtual links.
//
// Solvers (same problem, same warm start = the state on entry):
//   GaussNewton: our Levenberg-Marquardt on the analytic marker (station) Jacobians, with the
//     second-order term sum_i w_i e_i . d2p_i (a damped Newton method; Gauss-Newton alone where
//     that matrix is not positive definite). Steps are taken in Simbody's generalized speeds u
//     (ball/free rotations: R_FM <- exp([du]x) R_FM, no Euler angles, no singularity), except
//     for joints with ranges when they are respected: those step in their pose coordinates c,
//     so the ranges are box bounds (projected Newton: variables at a limit whose gradient
//     points outwards are held; free variables a step would carry across a limit are put on
//     it and the rest re-solved). Gradient and matrices
//     come from subtree marker moments (composite-inertia form) and have the tree's sparsity;
//     they are factored with Featherstone's LTL (no fill-in), so no dense n^3 work.
//   Assembler: Simbody's Assembler with a Markers goal (the reference), the joints not solved
//     locked; the regularisation, if any, is an extra goal with a numerical gradient. It
//     works on Euler angles internally; ranges are not applied (status says if the solution
//     lies outside them), except a custom joint's clamped coordinates (Assembler::restrictQ).
// Custom joints (OpenSim's CustomJoint): their variables are their coordinates (Simbody's q,
// u = dq/dt) in both solvers; a coordinate with `clamped` has the box range [min, max] when
// ranges are respected. GaussNewton uses their exact twists (custom_joint.h) but no
// second-order term between two DOFs of the same custom joint (Gauss-Newton there).
#pragma once

#include <somato/core/model/status.h>
#include <somato/plugin/system/system.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace somato {

enum class IkSolver { GaussNewton, Assembler };
const char* toString(IkSolver);

struct IkOptions {
  IkSolver solver = IkSolver::GaussNewton;
  /// Joints solved for (names). Empty: every joint with DOF whose child's subtree carries a
  /// model marker. See determinedJoints() for a set the markers determine.
  std::vector<std::string> joints;
  double regularization = 0;   ///< lambda (m^2/rad^2, m^2/m^2), see the file comment
  /// GaussNewton: keep the coordinates inside Joint::ranges; both solvers: keep clamped
  /// custom-joint coordinates inside [min, max].
  bool respect_ranges = true;
  int max_iterations = 100;
  /// Converged when the step is below this (rad, m; max norm) or F stops decreasing.
  double step_tolerance = 1e-10;
  /// Also converged when a (nearly undamped) Gauss-Newton step promises to lower F by less
  /// than this fraction of F (F of a noisy frame never reaches 0).
  /// The cost left to gain is then about this fraction or less
  /// (tests/plugin/kinematics/test_marker_ik.cpp: within 1e-9 relative of a tightly converged
  /// solve). 0: only the step test.
  double cost_tolerance = 1e-12;
  double assembler_accuracy = 1e-12;  ///< Simbody Assembler::setAccuracy
  /// Per-marker weights replacing the model's (Marker::weight), by marker name.
  std::map<std::string, double> weights;
  /// A frame whose usable markers all lie within this distance of their centroid (m) is
  /// degenerate (e.g. every marker written as (0,0,0)): it fails with NoData, nothing fitted.
  double min_marker_spread_m = 0.01;
  /// A frame needs at least min(min_markers, ceil(solvedDofCount() / 3)) usable markers (3:
  /// what places a free rigid body); fewer: NoData, nothing fitted.
  int min_markers = 3;
};

/// Outcome of one frame: IkFrameResult::status, a Status whose code is one of
///   Ok              step or decrease below tolerance
///   Underdetermined solved, but the markers present do not determine every solved DOF (those
///                   stay at the warm start); a warning, the message names the missing markers
///   IterationLimit  iteration limit reached (pose = last iterate)
///   NoData          no usable data in the frame: no marker, fewer than IkOptions::min_markers,
///                   or all within IkOptions::min_marker_spread_m of one point (degenerate:
///                   the message says "all 27 markers within 0.0 mm of (0, 0, 0) m"); pose
///                   unchanged; the frame failed
///   NumericalFailure the solver threw (the message says how); the frame failed
/// The integer written to the status column of `somato ik`'s ik_errors.sto is the StatusCode's
/// value (somato/core/model/status.h): 0, 8, 2, 9 and 4.

/// True when a frame has no pose (NoData, NumericalFailure); Ok, Underdetermined and
/// IterationLimit frames have one.
bool ikFrameFailed(StatusCode code);

struct IkFrameResult {
  Status status;  ///< code and message (see above); the message is empty when the code is Ok
  int iterations = 0;
  int markers_used = 0;
  double rms_error_m = 0;  ///< sqrt(mean over used markers of |p - o|^2), unweighted (m)
  double max_error_m = 0;  ///< max over used markers of |p - o| (m)
  double cost = 0;         ///< F at the solution (m^2, weighted)
  int ranges_active = 0;   ///< GaussNewton: coordinates on a range limit at the solution
  /// The coordinates on a range limit (indices into Topology::coordinate_names; size
  /// ranges_active; empty unless GaussNewton respects ranges).
  std::vector<int> limited_coordinates;
  /// |p_i - o_i| per observation row (m), in the order of the observed names; NaN for a
  /// marker not used in this frame (missing, at the origin, weight 0, name unknown) and for
  /// every marker of a failed frame.
  Eigen::VectorXd marker_errors_m;
  /// Observations exactly at (0,0,0) treated as missing (a common "missing" encoding of C3D
  /// and TRC exporters) because other markers of the frame are elsewhere.
  int markers_at_origin = 0;
  /// NoData because the usable markers all lie within IkOptions::min_marker_spread_m of one
  /// point.
  bool degenerate = false;
};

/// Inverse kinematics for one model and one marker file layout (scratch inside: one per
/// thread). Example:
///   MarkerIk ik(system, trc.marker_names, options);      // names in the file's order
///   SimTK::State state = system.makeDefaultState();      // initial guess for frame 0
///   for (int f = 0; f < trc.frames(); ++f) {
///     for (int k = 0; k < n; ++k) obs.row(k) = trc.positionM(f, k).transpose();
///     IkFrameResult r = ik.solveFrame(obs, state);       // state: guess in, pose out
///   }
class MarkerIk {
 public:
  /// `observed_names`: the marker names of the file, in its column order. Names the model
  /// lacks are ignored and listed in unknownNames(). Throws InputError if no name matches a
  /// model marker, if a joint in options.joints is unknown, a virtual link or has no DOF, or
  /// a weight names an unknown marker or is negative / not finite.
  MarkerIk(const SomatoSystem& system, const std::vector<std::string>& observed_names,
           IkOptions options = {});
  ~MarkerIk();
  MarkerIk(const MarkerIk&) = delete;
  MarkerIk& operator=(const MarkerIk&) = delete;

  /// The observed names as given (the rows of observations and of marker_errors_m).
  const std::vector<std::string>& observedNames() const { return observed_; }
  /// Per observed row: the model marker it is fitted to, or "" when it never takes part
  /// (name unknown to the model, weight 0).
  std::vector<std::string> fittedMarkerNames() const;
  const std::vector<std::string>& unknownNames() const { return unknown_; }
  /// Model markers that the file does not have.
  const std::vector<std::string>& unobservedMarkers() const { return unobserved_; }
  const std::vector<std::string>& solvedJoints() const { return joint_names_; }
  int solvedDofCount() const { return nfree_; }
  const IkOptions& options() const { return options_; }
  const SomatoSystem& system() const { return system_; }

  /// Solves one frame. `observations_m`: n_observed x 3 positions in G (m), rows in the
  /// order of `observed_names`, NaN where missing. `state`: the initial guess on entry (the
  /// previous frame's solution), the solution on exit, realized to Stage::Position. Never
  /// throws for a bad frame: the status says what happened. Throws std::invalid_argument if
  /// the matrix has the wrong size.
  IkFrameResult solveFrame(const Eigen::MatrixX3d& observations_m, SimTK::State& state);

  /// GaussNewton's local model at `state` (realized to Position; the pose is not changed):
  /// returns F (m^2) and fills its gradient (size solvedDofCount()) and Hessian (square)
  /// over the solver's variables: per solved joint in order, its generalized speeds u (rad,
  /// m; a step du turns R_FM into exp([du]x) R_FM), or its pose coordinates (rotation vector
  /// rad, position m, angle rad; Topology::coordinate_names order) for a joint with ranges
  /// when options().respect_ranges. `second_order` false: the Gauss-Newton matrix 2 J^T W J
  /// (+ lambda terms) instead of the Hessian. Throws std::invalid_argument on a wrong size.
  double localModel(const Eigen::MatrixX3d& observations_m, const SimTK::State& state,
                    Eigen::VectorXd& gradient, Eigen::MatrixXd& hessian, bool second_order = true);
  /// Moves `state` by a step `dx` of the solver's variables (see localModel; no range
  /// projection); `state` is realized to Position before and after. Throws
  /// std::invalid_argument on a wrong size.
  void stepState(const Eigen::VectorXd& dx, SimTK::State& state);

  /// Model positions of the observed markers for a state realized to Position (n_observed x
  /// 3, NaN rows for unknown names).
  Eigen::MatrixX3d markerPositions(const SimTK::State& state) const;

  /// The marker Jacobian d p_GM / du over ALL generalized speeds (3 n_observed x ndof; rows
  /// x, y, z per observed name, zero rows for unknown names) at a state realized to Position
  /// (analytic, from the station Jacobians; m/rad and m/m).
  Eigen::MatrixXd markerJacobian(const SimTK::State& state) const;

 private:
  struct Impl;
  const SomatoSystem& system_;
  IkOptions options_;
  std::vector<std::string> observed_, unknown_, unobserved_, joint_names_;
  int nfree_ = 0;
  std::unique_ptr<Impl> impl_;
};

/// A set of joints (names, in topology order) whose DOF the model's markers determine at the
/// reference pose: joints are taken from the root outwards, each kept only if the weighted
/// marker Jacobian of all kept DOF, columns scaled to unit length, keeps its smallest singular
/// value above min_singular of its largest
/// (well conditioned, not just full rank). Joints that do not make the cut (e.g. a ball joint with
/// one marker beyond it, or a chain of unmarked vertebrae) are left out.
std::vector<std::string> determinedJoints(const SomatoSystem& system, double min_singular = 1e-3);

}  // namespace somato
