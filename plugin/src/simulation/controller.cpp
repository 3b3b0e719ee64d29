#include <somato/plugin/simulation/controller.h>

#include <cmath>
#include <stdexcept>

namespace somato {

namespace {
void checkTension(const PathForceParameters& p, double t, double time_s) {
  if (std::isfinite(t) && t >= 0) return;
  Diagnostic d;
  d.file = p.where.file;
  d.line = p.where.line;
  d.element = "wire";
  d.name = p.name;
  d.message = "desired tension at time " + std::to_string(time_s) + " s is " + std::to_string(t) +
              " N (must be finite and >= 0)";
  throw InputError({d});
}
}  // namespace

MuscleTensionController::MuscleTensionController(const SimulationModel& sim, double gain)
    : sim_(sim), gain_(gain), targets_(sim.forces().size()) {
  if (!(gain > 0 && gain <= 1))
    throw std::invalid_argument("MuscleTensionController: gain must be in (0, 1]");
}

void MuscleTensionController::setDesiredTension(int wire, double tension_N) {
  if (wire < 0 || wire >= sim_.forces().size())
    throw std::invalid_argument("setDesiredTension: no wire " + std::to_string(wire));
  checkTension(sim_.forces().parameters()[wire], tension_N, 0);
  setDesiredTension(wire, [tension_N](double) { return tension_N; });
}

void MuscleTensionController::setDesiredTension(int wire, std::function<double(double)> f) {
  if (wire < 0 || wire >= sim_.forces().size())
    throw std::invalid_argument("setDesiredTension: no wire " + std::to_string(wire));
  const PathForceParameters& p = sim_.forces().parameters()[wire];
  if (!p.is_muscle)
    throw std::invalid_argument("setDesiredTension: '" + p.name + "' is not a muscle");
  targets_[wire] = std::move(f);
}

double MuscleTensionController::desiredTension(int path, double time_s) const {
  if (!targets_[path]) return 0;
  const double t = targets_[path](time_s);
  checkTension(sim_.forces().parameters()[path], t, time_s);
  return t;
}

void MuscleTensionController::apply(const SimulationModel& sim, SimTK::State& state) const {
  ControllerWorkspace ws;
  apply(sim, state, ws);
}

void MuscleTensionController::apply(const SimulationModel& sim, SimTK::State& state,
                                    ControllerWorkspace& ws) const {
  sim.simulatedSystem().system().realize(state, SimTK::Stage::Velocity);
  const WireForceElement& f = sim.forces();
  f.evaluate(state, ws.length_m, ws.speed_m_per_s, ws.passive_N, ws.total_N);
  const SimTK::Vector& a = f.activeTensions(state);
  Eigen::VectorXd& next = ws.next_N;
  next.resize(f.size());
  for (int i = 0; i < f.size(); ++i) next[i] = a[i];
  for (int i = 0; i < f.size(); ++i) {
    if (!targets_[i]) continue;
    const double td = desiredTension(i, state.getTime());
    next[i] = std::max(0.0, a[i] + gain_ * (td - ws.total_N[i]));
  }
  f.setActiveTensions(state, next);
}

SimulationRun::Control MuscleTensionController::asControl() const {
  // Each copy of the Control (one per run) carries its own workspace.
  return [this, ws = ControllerWorkspace()](const SimulationModel& sim,
                                            SimTK::State& state) mutable { apply(sim, state, ws); };
}

}  // namespace somato
