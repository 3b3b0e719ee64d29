// somato/plugin/simulation/controller.h -- a muscle-tension feedback controller for forward
// dynamics: tracks desired muscle tensions by computing the active tension input of each muscle.
//
// At every control instant (the run's report interval) with measured total tension
// T = a + T_passive(state) (N) and desired tension T_d(t) (N), the active input is updated
//     a <- max(0, a + gain (T_d - T))
// (discrete integral feedback on the tension error; gain = 1 gives a = T_d - T_passive, exact
// at the control instant; 0 < gain < 1 smooths). Desired tensions below the passive tension
// cannot be reached (a >= 0): then a = 0.
//
// The controller holds only its targets (read-only while runs use it); the scratch of apply()
// is a ControllerWorkspace, and each Control made by asControl() carries its own.
//
//   MuscleTensionController ctl(sim);   // sim: a SimulationModel (or a Simulation)
//   ctl.setDesiredTension(sim.system().model().findWire("brachialis"), 100.0);
//   sim.setControl(ctl.asControl());
#pragma once

#include <somato/plugin/simulation/simulation.h>

#include <functional>
#include <vector>

namespace somato {

/// The scratch of MuscleTensionController::apply (lengths, speeds, tensions per path).
struct ControllerWorkspace {
  Eigen::VectorXd length_m, speed_m_per_s, passive_N, total_N, next_N;
};

class MuscleTensionController {
 public:
  /// gain in (0, 1] (dimensionless). Throws std::invalid_argument otherwise.
  explicit MuscleTensionController(const SimulationModel& sim, double gain = 1.0);

  /// Constant desired tension (N, finite, >= 0) of muscle wire `wire` (index into
  /// Model::wires). Throws InputError (names the muscle) for NaN or negative tensions,
  /// std::invalid_argument for a wire that is not a muscle.
  void setDesiredTension(int wire, double tension_N);
  /// Time-varying desired tension T_d(t_s) in N for one muscle (same checks, at use).
  void setDesiredTension(int wire, std::function<double(double)> tension_N_of_time_s);
  /// Desired tension (N) of a path at time t (s); 0 for paths without a target (those are
  /// left alone: their active input is not changed).
  double desiredTension(int path, double time_s) const;
  bool hasTarget(int path) const { return targets_[path] != nullptr; }

  /// Measures the state's tensions (realizes it to Velocity) and writes the new active inputs.
  void apply(const SimulationModel& sim, SimTK::State& state, ControllerWorkspace& ws) const;
  void apply(const SimulationModel& sim, SimTK::State& state) const;  ///< own workspace
  /// A SimulationRun::Control calling apply with a workspace of its own; every copy (one per
  /// run) has its own. Keeps a reference to this controller.
  SimulationRun::Control asControl() const;

 private:
  const SimulationModel& sim_;
  double gain_;
  std::vector<std::function<double(double)>> targets_;
};

}  // namespace somato
