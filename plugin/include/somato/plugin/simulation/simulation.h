// somato/plugin/simulation/simulation.h -- forward dynamics of a somato Model (docs/method.md
// section 4): the SomatoSystem with all wire/cartilage force elements (forces.h), gravity, bodies
// welded to ground, an integrator, and recording of states, tensions, lengths and the energy
// budget.
//
// Virtual links are massless and quasi-static by default (carried by the force element, not
// in Simbody's tree); with SimulationOptions::quasi_static_virtual_links = false (or no
// dampers) they get a small regularising mass instead. docs/forward-dynamics.md quantifies
// both against the massless limit on models/arm_biceps.xml. The default integrator is our
// Dormand-Prince 5(4) at accuracy 1e-6 (docs/forward-dynamics.md, "Integrator").
//
// Fixed bodies (fixed_body_as_root, the default): the first fixed body becomes the root of the
// simulated tree, welded to ground by a Weld *mobilizer* -- the joints on its path to ground
// are reversed (parent and child swapped) and the old root's joint to ground is dropped -- so
// no constraint is needed (a Weld constraint makes Simbody's accelerations ~2.5x dearer).
// The simulated system (simulatedSystem()) then has its own coordinates; everything recorded
// (SimulationRecord, states.sto) is in the model's coordinates (system()), mapped through the
// body poses and velocities (toModelState).
//
// Model and run: a SimulationModel (the systems, the force element, the coordinate mappings,
// the welds, the set-up warnings, the options) is built once and then only read; a
// SimulationRun (the state, the integrator or stepper, the control, the recorder's scratch)
// refers to one model and advances its own state. Runs on one model share nothing that
// changes: advanced in turn, each gives the frames it gives alone. Two threads must not advance
// runs of one model at the same time: Simbody 3.7 realizes a System's forces (Stage::Dynamics)
// through one task object of its force subsystem (WireForceElement's own scratch is per State);
// concurrent runs need one SimulationModel each. Simulation is a model
// with one run, for the common single-run use.
//
//   Simulation sim(loadModel("models/arm_biceps.xml"));
//   SimulationRecord rec;
//   SimulationReport r = sim.run(2.0, rec);   // 2 s; rec keeps every frame computed
//
//   const SimulationModel model(loadModel("models/arm_biceps.xml"));   // shared, read-only
//   SimulationRun run(model);                            // several, advanced one at a time
//   r = run.run(2.0, rec);
#pragma once

#include <somato/core/model/status.h>
#include <somato/plugin/forces/forces.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace somato {

enum class IntegratorKind {
  /// somato's explicit Dormand-Prince 5(4) (FSAL: 6 evaluations per step) with a PI step
  /// controller and the RMS error norm of Rosenbrock below (default; docs/forward-dynamics.md
  /// "Integrator" says why).
  DormandPrince,
  RungeKuttaMerson,    ///< Simbody's explicit 4th order, error control
  RungeKuttaFeldberg,  ///< explicit 4/5th order, error control
  RungeKutta3,         ///< explicit 3rd order, error control
  CPodes,              ///< implicit BDF (stiff), error control
  Verlet,              ///< semi-explicit 2nd order, error control
  /// somato's linearly implicit ROS2 (Rosenbrock-W, 2nd order, L-stable; error control by
  /// the embedded 1st-order solution) with the analytic path stiffness and damping
  /// (WireForceElement::tensionLinearization) and Simbody's mass matrix: one Cholesky of
  /// M + g h C + g^2 h^2 K per step, two force evaluations. Not the default: on human53 at
  /// 1e-6 it takes ~30x more steps than RK-Merson (docs/forward-dynamics.md, "Integrator").
  Rosenbrock,
};
/// "dopri5", "rosenbrock" (or "ros2"), "rkmerson", "rkfeldberg", "rk3", "cpodes", "verlet". Throws
/// std::invalid_argument.
IntegratorKind integratorFromString(const std::string& name);
const char* toString(IntegratorKind kind);

struct SimulationOptions {
  IntegratorKind integrator = IntegratorKind::DormandPrince;
  /// Integrator relative accuracy, per step (dopri5 and rosenbrock: the RMS over q (in u units,
  /// rad or m), u (rad/s, m/s) and the element's z of the local error estimate, u and z each
  /// relative to max(1, |y_i|); Simbody's integrators: their own norm).
  double accuracy = 1e-6;
  double fixed_step_s = 0;          ///< > 0: fixed step size (no error control)
  double max_step_s = 0;            ///< > 0: upper limit of the step
  double report_interval_s = 0.01;  ///< recording (and control) interval
  /// Bodies welded to ground at the initial pose, in addition to the model's <fixed> bodies
  /// when use_model_fixed_bodies.
  std::vector<std::string> fixed_bodies;
  bool use_model_fixed_bodies = true;
  /// true: the first fixed body is made the root of the simulated tree (Weld mobilizer to
  /// ground, no constraint); further fixed bodies get a Constraint::Weld. false: every fixed
  /// body gets a Constraint::Weld (the model's tree is simulated as it is).
  bool fixed_body_as_root = true;
  /// true (default): virtual links are massless and quasi-static (forces.h: their pose is
  /// carried by the force element, their velocity follows from zero net wrench), so they are
  /// not in Simbody's tree. This needs dampers: with forces.dampers = false the regularising
  /// mass below is used instead. false: always the regularising mass.
  bool quasi_static_virtual_links = true;
  /// Regularising mass of every virtual link (when not quasi-static); the error against the
  /// massless limit is first order in it (arm_biceps, fast swing: ~4 % of the motion at
  /// 0.01 kg; see docs/forward-dynamics.md).
  double virtual_link_mass_kg = 0.01;
  double virtual_link_radius_m = 0.01;  ///< inertia = m r^2 I about the link origin
  ForceElementOptions forces;
};

/// Recorded frames (one row per report time; the first row is the initial state).
struct SimulationRecord {
  std::vector<double> time_s;
  std::vector<Eigen::VectorXd> coordinates;  ///< ncoord (rad, m), Topology::coordinate_names
  std::vector<Eigen::VectorXd> speeds;       ///< ndof (rad/s, m/s), Topology::dof_names
  std::vector<Eigen::VectorXd> tensions_N;   ///< N_l, total tension (cartilage < 0 pushes)
  std::vector<Eigen::VectorXd> lengths_m;    ///< N_l
  /// kinetic, gravity potential, elastic potential, dissipated, active work, total (J);
  /// total = kinetic + gravity + elastic + dissipated - active work (constant).
  std::vector<Eigen::Matrix<double, 6, 1>> energy_J;
  static const std::vector<std::string>& energyLabels();
};

/// Outcome of a run: where it stopped and what it cost; status Ok, or IntegrationFailed with
/// a message naming the time and, if known, the element.
struct SimulationReport {
  Status status;
  double time_s = 0;       ///< time reached (s)
  int steps = 0;           ///< integrator steps taken (accepted)
  int rejected_steps = 0;  ///< steps rejected by the error control (and retried)
  long evaluations = 0;    ///< force-and-acceleration evaluations (Simbody: realizations)
};

/// The immutable part of a simulation, built once from a model: the systems, the force
/// element, the mappings to the model's coordinates, the welds, the warnings, the options.
/// Its methods only read it: one SimulationModel serves any number of SimulationRuns, advanced
/// one thread at a time (see the file comment).
class SimulationModel {
 public:
  /// Builds the system. Throws InputError for an invalid model or an unknown fixed body
  /// (names it and where it was given).
  explicit SimulationModel(Model model, SimulationOptions options = {});
  ~SimulationModel();
  SimulationModel(const SimulationModel&) = delete;
  SimulationModel& operator=(const SimulationModel&) = delete;

  /// The system of the model as given: its Model has the wires, its Topology names the
  /// recorded coordinates and speeds (SimulationRecord, states.sto).
  const SomatoSystem& system() const { return model_system_ ? *model_system_ : *system_; }
  /// The simulated Simbody system: a run's state and the states given to controls belong to
  /// it. The same object as system() unless rerooted() or quasiStaticVirtualLinks(); then
  /// its Model has the bodies and joints only (re-rooted), and its coordinates are its own.
  const SomatoSystem& simulatedSystem() const { return *system_; }
  /// The initial state of a run: the default pose, zero speeds, zero active tensions and
  /// energy integrals, t = 0, realized to Stage::Velocity.
  SimTK::State makeDefaultState() const;
  /// Writes the model-system state with the same body poses and velocities as a simulated
  /// state realized to Stage::Velocity (realizes model_state to Velocity). model_state must
  /// come from system() (e.g. system().makeDefaultState()).
  void toModelState(const SimTK::State& state, SimTK::State& model_state) const;
  /// Model pose coordinates and speeds (system() names) of a simulated state realized to
  /// Stage::Velocity; model_state is the scratch of toModelState.
  Eigen::VectorXd modelCoordinates(const SimTK::State& state, SimTK::State& model_state) const;
  Eigen::VectorXd modelSpeeds(const SimTK::State& state, SimTK::State& model_state) const;
  /// True if a fixed body was made the root of the simulated tree.
  bool rerooted() const { return rerooted_; }
  /// True if the virtual links are quasi-static (not Simbody bodies) in this simulation.
  bool quasiStaticVirtualLinks() const { return forces_->quasiStaticLinkCount() > 0; }
  const WireForceElement& forces() const { return *forces_; }
  const SimulationOptions& options() const { return options_; }
  /// Warnings found on set-up (e.g. a wire whose slack length exceeds its length at every
  /// sampled pose: it never pulls).
  const std::vector<Diagnostic>& warnings() const { return warnings_; }
  /// Link indices (in simulatedSystem()) of the welded bodies, in the order given (model's,
  /// then options').
  const std::vector<int>& fixedLinks() const { return fixed_links_; }

  /// Appends the frame of a state (realized here to Acceleration) to `record`; model_state is
  /// the scratch of toModelState (a state of system()).
  void recordFrame(const SimTK::State& state, SimTK::State& model_state,
                   SimulationRecord& record) const;
  /// The force (N, in ground) and moment about the body origin (N m, in ground) the weld
  /// exerts on fixed body k (index into fixedLinks()); state realized to Acceleration.
  void fixedBodyReaction(const SimTK::State& state, int k, Vec3& force_G_N,
                         Vec3& moment_G_Nm) const;
  /// Total mass (kg) of all bodies and virtual links (with their regularising mass unless
  /// quasi-static).
  double totalMass() const;

 private:
  SimulationOptions options_;
  std::unique_ptr<SomatoSystem> model_system_;  ///< the model's tree, only when rerooted
  std::unique_ptr<SomatoSystem> system_;
  std::unique_ptr<WireForceElement> forces_;
  bool rerooted_ = false;
  /// With model_system_: per model-system link, the simulated link of the same body (and of
  /// its parent, -1 ground), and the quasi-static link index (-1 if none)
  std::vector<int> map_link_, map_parent_, map_vl_;
  std::vector<int> fixed_links_;
  std::vector<SimTK::ConstraintIndex> welds_;  ///< per fixed link (invalid for the root)
  std::vector<Diagnostic> warnings_;
};

/// One run of a SimulationModel: its state, its integrator or stepper, its control and the
/// recorder's scratch. Refers to the model (which must outlive it) and changes only itself.
class SimulationRun {
 public:
  explicit SimulationRun(const SimulationModel& model);
  ~SimulationRun();
  SimulationRun(const SimulationRun&) = delete;
  SimulationRun& operator=(const SimulationRun&) = delete;

  const SimulationModel& model() const { return model_; }

  /// The current state (initially the default pose, zero speeds, t = 0). Realized to
  /// Stage::Velocity after construction, reset() and run() (also a failed run(), unless the
  /// state became non-finite): body transforms, velocities and modelCoordinates() can be
  /// read directly. Realize a copy to Acceleration for forces and reactions; a change
  /// through updState() invalidates the stages as usual.
  const SimTK::State& state() const { return state_; }
  SimTK::State& updState() { return state_; }
  /// Resets to the default pose, zero speeds, zero active tension and energy integrals.
  void reset();

  /// A per-report-interval control callback: may change discrete variables (active
  /// tensions) of the state it is given; called before each interval's integration.
  using Control = std::function<void(const SimulationModel&, SimTK::State&)>;
  void setControl(Control control) { control_ = std::move(control); }

  /// Integrates the current state for duration_s seconds, appending a frame to `record`
  /// every report interval (and the initial frame if `record` is empty). On an integrator
  /// failure or a non-finite force, stops with status IntegrationFailed and a message naming
  /// the time, the path with a non-finite force if any, and the path with the largest tension
  /// in the last good frame; `record` keeps every frame before the failure. The current state
  /// is advanced.
  SimulationReport run(double duration_s, SimulationRecord& record);

  /// Appends the frame of a state (realized here to Acceleration) to `record`.
  void recordFrame(const SimTK::State& state, SimulationRecord& record);
  /// Model pose coordinates and speeds (model().system() names) of a simulated state realized
  /// to Stage::Velocity.
  Eigen::VectorXd modelCoordinates(const SimTK::State& state);
  Eigen::VectorXd modelSpeeds(const SimTK::State& state);

 private:
  const SimulationModel& model_;
  const WireForceElement* forces_;  ///< model_.forces()
  SimTK::State model_state_;        ///< a state of model_.system(): the recorder's scratch
  SimTK::State state_;
  Control control_;
  /// IntegratorKind::Rosenbrock's stepping of state_ to t_next (the caller records frames).
  class RosenbrockStepper;
  std::unique_ptr<RosenbrockStepper> ros_;
  /// IntegratorKind::DormandPrince's stepping of state_ (the default).
  class DormandPrinceStepper;
  std::unique_ptr<DormandPrinceStepper> dopri_;
};

/// A SimulationModel with one SimulationRun on it: the single-run entry point. The model's
/// methods are its own; the run's are forwarded.
class Simulation : public SimulationModel {
 public:
  explicit Simulation(Model model, SimulationOptions options = {});
  ~Simulation();

  using SimulationModel::modelCoordinates;
  using SimulationModel::modelSpeeds;
  using SimulationModel::recordFrame;

  const SimulationModel& model() const { return *this; }
  SimulationRun& simulationRun() { return run_; }

  const SimTK::State& state() const { return run_.state(); }
  SimTK::State& updState() { return run_.updState(); }
  void reset() { run_.reset(); }
  using Control = SimulationRun::Control;
  void setControl(Control control) { run_.setControl(std::move(control)); }
  SimulationReport run(double duration_s, SimulationRecord& record) {
    return run_.run(duration_s, record);
  }
  void recordFrame(const SimTK::State& state, SimulationRecord& record) {
    run_.recordFrame(state, record);
  }
  Eigen::VectorXd modelCoordinates(const SimTK::State& state) {
    return run_.modelCoordinates(state);
  }
  Eigen::VectorXd modelSpeeds(const SimTK::State& state) { return run_.modelSpeeds(state); }

 private:
  SimulationRun run_;
};

}  // namespace somato
