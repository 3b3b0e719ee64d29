// somato/plugin/dynamics/statics.h -- static equilibrium of a model hanging from a fixed body:
// the pose where gravity and the elastic wires and cartilages balance,
// found by minimising the potential energy instead of letting a damped simulation settle.
//
// Energy (J), over the body coordinates and the virtual-link poses, the fixed body welded:
//     V(q) = sum_b m_b (-g . p_G,com_b)  +  sum_i E_i(l_i(q))
// E_i the elastic energy of path i with the forward-dynamics force law and parameters
// (forces.h: resolveForceParameters; the core path law, somato/core/paths/path_law.h:
// elasticEnergy, springTension; dampers play no part at rest, active tensions are zero):
// 1/2 k max(0, l - l0)^2 for wires (with the toe region's cubic start), 1/2 k (l - l0)^2 for
// cartilages. Virtual links are massless (no gravity), free 6-DOF bodies.
//
// Coordinates and steps: the solved system (system()) is the model re-rooted at the fixed
// body -- a Weld mobilizer from ground to it, the joints on its path to ground reversed, the
// old root's joint dropped (the same tree Simulation simulates; docs/forward-dynamics.md,
// "Boundary conditions") -- with the virtual links as massless Free mobilizers. Steps are in
// Simbody's u space: ball joints R_FM <- exp(du) R_FM (du a rotation vector in F), free joints
// the same and p_FM <- p_FM + dp (in F), pins angle += du. The gradient of V in those
// directions is the generalized-force residual
//     g = dV/du = -(tau_gravity + tau_wires) = -tau_gravity + J^T T     (size ndof, N m / N)
// tau_gravity from Simbody (m g at every mass centre through J^T), J = dl/du from
// StateWireKinematics, T the passive tensions at ldot = 0. g = 0 is the static balance.
//
// Solver: Newton's method with the Hessian from forward differences of the analytic gradient
// (one gradient per DOF, symmetrised), which contains all three parts -- J^T diag(k) J of the
// taut paths, the geometric term sum T_i d2l_i, and gravity's part. While differencing, every
// wire keeps the taut/slack state it has at the current pose (differences across a slack kink
// would put its stiffness into some columns only: an unsymmetric, even indefinite artefact of
// order k). The Hessian is factorised H = P^T L D L^T P (Eigen's LDLT) and each pivot d
// replaced by max(|d|, mu max|d|) (a saddle direction is taken downhill), mu = 1e-10 raised by
// 10 whenever the line search fails; the step is scaled to the per-mobilizer limits and an
// Armijo backtracking line search on V accepts it (at V's round-off level a step is accepted
// if it lowers max |g|). Converged when max |g| <= relative_tolerance * W * 1 m, W the total
// weight (N). Finding which wires are taut is the slow part, so solve() first runs the same
// Newton method on C1-smoothed wire laws of shrinking width (StaticsOptions::
// smoothing_widths_m; a smoothed law is differenced as it is, without freezing), then on the
// exact law from that pose. human53 from its default pose: 54 iterations (26 16 6 6 per
// stage), ~1.7 s CPU; 218 iterations and ~6 s with the exact law only (docs/forward-dynamics.md,
// "Statics").
//
// Model and workspace: a StaticSolver is immutable once built (the systems, the force laws, the
// options) and may serve several threads at once; each thread passes its own StaticsWorkspace
// (the scratch of one computation) and its own state. The overloads without a workspace make
// one per call.
//
//   const StaticSolver statics(loadModel("models/human53.xml"), {});   // <fixed body="head"/>
//   StaticsWorkspace ws(statics);                                      // one per thread
//   SimTK::State s = statics.makeDefaultState();
//   StaticsReport r = statics.solve(s, ws);  // r.status.ok(), r.iterations, r.max_gradient
//   Vec3 f, m; statics.fixedBodyReaction(s, ws, f, m);   // f = -(total weight vector)
#pragma once

#include <somato/core/model/status.h>
#include <somato/plugin/forces/forces.h>

#include <Eigen/Cholesky>

#include <memory>
#include <string>
#include <vector>

namespace somato {

class SimulationModel;
class StaticSolver;

struct StaticsOptions {
  /// Body welded to ground (at its default pose), in addition to the model's <fixed> bodies
  /// when use_model_fixed_bodies. At most one in all. None is allowed only when no body has a
  /// free joint to ground (the model already hangs from ground).
  std::vector<std::string> fixed_bodies;
  bool use_model_fixed_bodies = true;
  int max_iterations = 400;  ///< Newton iterations (human53 from its default pose: see docs)
  /// Converged when max |g| <= relative_tolerance * (total weight, N) * 1 m (N m and N).
  double relative_tolerance = 1e-9;
  double hessian_difference_step = 1e-7;  ///< forward-difference step of the Hessian (rad, m)
  /// Step limits per mobilizer and Newton iteration: norm of the rotation increment (rad) and
  /// of the translation increment (m); the whole step is scaled down to meet them.
  double max_rotation_step_rad = 0.5;
  double max_translation_step_m = 0.05;
  /// Continuation of the wires' law (s = l - l0): one Newton stage per width e (m), in this
  /// order, with the C1 law k (s + e)^2 / (4 e) on |s| < e (0 below, k s above) for every wire
  /// (also those with a toe region; the path law's smoothedSpringTension of width e), each to max
  /// |g| <= smoothed_relative_tolerance * W * 1 m * e / smoothing_widths_m[0] (W the weight, N);
  /// then the exact law (with its toe region) to relative_tolerance. Empty: the exact law from the
  /// start (human53 with the default toe region: 196 iterations instead of 61; linear law: 218
  /// instead of 54).
  std::vector<double> smoothing_widths_m = {1e-3, 1e-4, 1e-5};
  /// Toe region (m) of every wire whose parameters give none, exactly as
  /// ForceElementOptions::toe_stretch_m (same default), so statics and Simulation share one
  /// force law. 0: the linear law.
  double toe_stretch_m = 1e-3;
  double smoothed_relative_tolerance = 3e-3;
};

/// Outcome of a solve. Energies of the final iterate.
struct StaticsReport {
  /// Ok: converged (max |g| <= tolerance). Otherwise the message gives the iterations, the
  /// residual, the DOF where it is largest and why: IterationLimit (max_iterations reached),
  /// NotConverged (no step lowers the energy), InvalidInput (non-finite energy or gradient at
  /// the start pose), NumericalFailure (the Hessian or gradient became non-finite).
  Status status;
  int iterations = 0;  ///< Newton iterations (Hessians formed)
  /// iterations per stage: one per StaticsOptions::smoothing_widths_m, then the exact law
  std::vector<int> stage_iterations;
  int gradient_evaluations = 0;  ///< including the Hessians' columns
  double energy_J = 0;           ///< V = gravity_energy_J + elastic_energy_J
  double gravity_energy_J = 0;   ///< sum m (-g . p_com), zero at height 0
  double elastic_energy_J = 0;
  double max_gradient = 0;    ///< max |g| (N m for rotations, N for translations)
  int max_gradient_dof = -1;  ///< where (system().topology().dof_names)
  double tolerance = 0;       ///< the convergence threshold on max |g|
};

/// The scratch of a StaticSolver's computations (wire kinematics, forces, the Hessian and its
/// factorisation, the law's current smoothing width): one per thread. Sized from, and used
/// only with, the solver it is made for.
class StaticsWorkspace {
 public:
  explicit StaticsWorkspace(const StaticSolver& solver);
  ~StaticsWorkspace();
  StaticsWorkspace(StaticsWorkspace&&) noexcept;
  StaticsWorkspace& operator=(StaticsWorkspace&&) noexcept;

 private:
  friend class StaticSolver;
  std::unique_ptr<StateWireKinematics> kin_;
  SimTK::Vector_<SimTK::SpatialVec> body_forces_;  ///< gravity on the bodies (N, N m)
  SimTK::Vector tau_;                              ///< generalized gravity forces
  Eigen::VectorXd T_, g_scratch_;  ///< tensions (N), the gradient of a Hessian column
  Eigen::MatrixXd H_;
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
  std::vector<PathLawRegion> region_;  ///< per path: its branch at the Hessian's pose
  bool frozen_ = false;                ///< gradient() with region_ frozen (Hessian columns)
  double smoothing_m_ = 0;             ///< solve()'s current width (m); 0 = the exact law
  SimTK::State model_state_;           ///< a state of modelSystem() (modelCoordinates)
};

/// Static equilibrium of a model with one body welded to ground. Immutable once built: one
/// solver serves any number of threads, each with its own StaticsWorkspace and state.
class StaticSolver {
 public:
  /// Throws InputError (naming the body and where it was given) for an unknown fixed body,
  /// for more than one fixed body, or for none when a body has a free joint to ground; and
  /// for an invalid model. Throws std::invalid_argument for options out of range.
  explicit StaticSolver(Model model, StaticsOptions options = {});
  ~StaticSolver();
  StaticSolver(const StaticSolver&) = delete;
  StaticSolver& operator=(const StaticSolver&) = delete;

  /// The solved system: re-rooted at the fixed body, massless Free virtual links, no force
  /// elements (V and g are computed here). Its coordinates are its own (topology()).
  const SomatoSystem& system() const { return *system_; }
  /// The model as given and its system (model coordinates).
  const SomatoSystem& modelSystem() const { return *model_system_; }
  /// Per path (wires then cartilages) the force law used (resolveForceParameters on the
  /// lengths at the model's default pose, as Simulation does).
  const std::vector<PathForceParameters>& parameters() const { return params_; }
  /// Name of the fixed body ("" if none) and its link index in system() (-1 if none).
  const std::string& fixedBody() const { return fixed_body_; }
  int fixedLink() const { return fixed_link_; }
  double totalMass() const { return total_mass_kg_; }  ///< kg, bodies only
  double weight() const;                               ///< N, total mass times |g|
  const StaticsOptions& options() const { return options_; }

  /// system()'s default pose (the model's default pose), zero speeds, Stage::Position.
  SimTK::State makeDefaultState() const;

  /// Newton's method from the state's pose; writes the last iterate (the equilibrium when
  /// converged; else the lowest-energy pose found) and realizes Stage::Position. Never throws
  /// for non-convergence or a non-finite energy: the report's status says what happened.
  StaticsReport solve(SimTK::State& state, StaticsWorkspace& ws) const;
  StaticsReport solve(SimTK::State& state) const;  ///< with a workspace of its own

  /// V (J) at a state realized to Stage::Position; its gravity and elastic parts if asked.
  double energy(const SimTK::State& state, StaticsWorkspace& ws, double* gravity_J = nullptr,
                double* elastic_J = nullptr) const;
  double energy(const SimTK::State& state, double* gravity_J = nullptr,
                double* elastic_J = nullptr) const;
  /// g = dV/du = -(tau_gravity + tau_wires) (size ndof, N m / N) at a state realized to
  /// Stage::Position.
  void gradient(const SimTK::State& state, StaticsWorkspace& ws, Eigen::VectorXd& g) const;
  void gradient(const SimTK::State& state, Eigen::VectorXd& g) const;
  /// Lengths (m) and passive tensions at rest (N, cartilage < 0 pushes), size N_l, at a state
  /// realized to Stage::Position.
  void tensions(const SimTK::State& state, StaticsWorkspace& ws, Eigen::VectorXd& length_m,
                Eigen::VectorXd& tension_N) const;
  void tensions(const SimTK::State& state, Eigen::VectorXd& length_m,
                Eigen::VectorXd& tension_N) const;
  /// Applies a step du (size ndof, u-space, see the file comment) to the state's pose;
  /// invalidates Stage::Position.
  void perturb(SimTK::State& state, const Eigen::VectorXd& du) const;

  /// The force (N, ground) and moment about the fixed body's origin (N m, ground) the weld
  /// exerts on the model if the model is at rest in this pose: minus the sum of all weights and
  /// of all path forces on the bodies (path forces cancel in pairs but for points on ground),
  /// moments included. Meaningful at an equilibrium (solve()); SimulationModel::fixedBodyReaction
  /// at the same pose is the independent check (it also needs zero accelerations). State
  /// realized to Stage::Position. Zero if there is no fixed body.
  void fixedBodyReaction(const SimTK::State& state, StaticsWorkspace& ws, Vec3& force_G_N,
                         Vec3& moment_G_Nm) const;
  void fixedBodyReaction(const SimTK::State& state, Vec3& force_G_N, Vec3& moment_G_Nm) const;

  /// Writes the state's pose into a state of sim.simulatedSystem() (skeletal mobilizers from
  /// the bodies' ground poses; quasi-static virtual links through the force element; speeds
  /// zero) and realizes it to Stage::Velocity. sim must simulate the same model with the same
  /// fixed body; sim_state must be one of its states (e.g. a copy of a run's state()).
  void toSimulationState(const SimTK::State& state, const SimulationModel& sim,
                         SimTK::State& sim_state) const;
  /// The pose in the model's own coordinates (modelSystem().topology().coordinate_names).
  Eigen::VectorXd modelCoordinates(const SimTK::State& state, StaticsWorkspace& ws) const;
  Eigen::VectorXd modelCoordinates(const SimTK::State& state) const;

 private:
  /// Fits every mobilizer of `to` (a system with bodies/virtual links named as in system())
  /// to the ground poses of `state`'s bodies; skips links `to` has that system() lacks.
  void fitPoses(const SimTK::State& state, const SomatoSystem& to, SimTK::State& to_state) const;
  void hessian(SimTK::State& state, StaticsWorkspace& ws, const Eigen::VectorXd& g,
               int* evaluations) const;
  void limitStep(Eigen::VectorXd& step, bool per_mobilizer) const;

  StaticsOptions options_;
  std::unique_ptr<SomatoSystem> model_system_;
  std::unique_ptr<SomatoSystem> system_;
  std::vector<PathForceParameters> params_;
  std::string fixed_body_;
  int fixed_link_ = -1;
  double total_mass_kg_ = 0;
};

}  // namespace somato
