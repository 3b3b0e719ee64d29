// Speed of forward dynamics: one force-and-acceleration evaluation (all wires and cartilages
// + Simbody's O(N) accelerations), the same without the wires, one integration step and the
// real-time factor of the gravity drop. Each with the default options (fixed body as the
// tree's root, quasi-static virtual links with the drag bound, 1 mm toe region, our
// Dormand-Prince 5(4)) and, in the same run, with _WeldMassiveLinks (the fixed body held by a
// Weld constraint, 0.01 kg regularising virtual-link mass). The gravity drop also with
// _RKMersonNoToeNoDragBound (Simbody's RK-Merson, the linear law, drag without the rate bound)
// and with the default options but one thing changed: _RKMerson (Simbody's RK-Merson), _NoToe,
// _NoDragBound, _Rosenbrock (somato's ROS2); and that integrator's per-step linearisation
// alone (BM_TensionLinearization).
#include <somato/core/model/model_xml.h>
#include <somato/plugin/simulation/simulation.h>

#include "random_model.h"

#include <benchmark/benchmark.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <memory>

namespace {

enum class Variant {
  Default,
  WeldMassiveLinks,
  RKMersonNoToeNoDragBound,
  RKMerson,
  NoToe,
  NoDragBound,
  Rosenbrock
};

const char* suffixOf(Variant v) {
  switch (v) {
    case Variant::Default:
      return "/";
    case Variant::WeldMassiveLinks:
      return "_WeldMassiveLinks/";
    case Variant::RKMersonNoToeNoDragBound:
      return "_RKMersonNoToeNoDragBound/";
    case Variant::RKMerson:
      return "_RKMerson/";
    case Variant::NoToe:
      return "_NoToe/";
    case Variant::NoDragBound:
      return "_NoDragBound/";
    case Variant::Rosenbrock:
      return "_Rosenbrock/";
  }
  return "?";
}

struct Case {
  std::string name;
  somato::Model model;
  std::vector<std::string> fixed;
  Variant variant = Variant::Default;
};

somato::SimulationOptions optionsOf(const Case* c) {
  somato::SimulationOptions opt;
  opt.fixed_bodies = c->fixed;
  switch (c->variant) {
    case Variant::Default:
      break;
    case Variant::WeldMassiveLinks:  // Weld constraint, 0.01 kg virtual links
      opt.fixed_body_as_root = false;
      opt.quasi_static_virtual_links = false;
      break;
    case Variant::RKMersonNoToeNoDragBound:
      opt.integrator = somato::IntegratorKind::RungeKuttaMerson;
      opt.forces.toe_stretch_m = 0;
      opt.forces.link_drag_limits_rates = false;
      break;
    case Variant::RKMerson:
      opt.integrator = somato::IntegratorKind::RungeKuttaMerson;
      break;
    case Variant::NoToe:
      opt.forces.toe_stretch_m = 0;
      break;
    case Variant::NoDragBound:
      opt.forces.link_drag_limits_rates = false;
      break;
    case Variant::Rosenbrock:
      opt.integrator = somato::IntegratorKind::Rosenbrock;
      break;
  }
  return opt;
}

std::vector<Case>& cases() {
  static std::vector<Case> all;
  return all;
}

/// Forces + accelerations: perturb u (invalidates Velocity), realize Acceleration.
void BM_ForceAndAcceleration(benchmark::State& st, const Case* c) {
  somato::Simulation sim(c->model, optionsOf(c));
  SimTK::State s = sim.state();
  const SimTK::MultibodySystem& sys = sim.simulatedSystem().system();
  double sign = 1;
  for (auto _ : st) {
    s.updU()[0] += sign * 1e-9;
    sign = -sign;
    sys.realize(s, SimTK::Stage::Acceleration);
    benchmark::DoNotOptimize(s.getUDot()[0]);
  }
  st.counters["dof"] = sim.simulatedSystem().ndof();
  st.counters["paths"] = sim.forces().size();
}

/// The same at a new pose, as every integrator stage has: perturb q (invalidates Position:
/// Simbody's position kinematics and articulated-body inertias are redone too).
void BM_ForceAndAccelerationNewPose(benchmark::State& st, const Case* c) {
  somato::Simulation sim(c->model, optionsOf(c));
  SimTK::State s = sim.state();
  const SimTK::MultibodySystem& sys = sim.simulatedSystem().system();
  double sign = 1;
  const int i = s.getNQ() > 4 ? 4 : 0;  // a joint angle, not a root quaternion component
  for (auto _ : st) {
    s.updQ()[i] += sign * 1e-9;
    sign = -sign;
    sys.realize(s, SimTK::Stage::Acceleration);
    benchmark::DoNotOptimize(s.getUDot()[0]);
  }
}

/// Baseline: the same simulation (virtual-link masses, gravity, welds) with the wire force
/// element disabled: what the wires add is the difference.
void BM_AccelerationNoWires(benchmark::State& st, const Case* c) {
  somato::Simulation sim(c->model, optionsOf(c));
  SimTK::State s = sim.state();
  sim.forces().setDisabled(s, true);
  const SimTK::MultibodySystem& sys = sim.simulatedSystem().system();
  double sign = 1;
  for (auto _ : st) {
    s.updU()[0] += sign * 1e-9;
    sign = -sign;
    sys.realize(s, SimTK::Stage::Acceleration);
    benchmark::DoNotOptimize(s.getUDot()[0]);
  }
}

/// The wires' part alone: lengths, J, speeds, tensions and -J^T T for a realized state.
void BM_WireForcesOnly(benchmark::State& st, const Case* c) {
  somato::Simulation sim(c->model, optionsOf(c));
  SimTK::State s = sim.state();
  sim.simulatedSystem().system().realize(s, SimTK::Stage::Velocity);
  for (auto _ : st) benchmark::DoNotOptimize(sim.forces().generalizedForces(s).data());
}

/// The linearisation the Rosenbrock integrator factors once per step: K = J^T diag(k) J and
/// C = J^T diag(c) J of all paths (incl. the paths' evaluation and Simbody's system Jacobian).
void BM_TensionLinearization(benchmark::State& st, const Case* c) {
  somato::Simulation sim(c->model, optionsOf(c));
  SimTK::State s = sim.state();
  sim.simulatedSystem().system().realize(s, SimTK::Stage::Velocity);
  Eigen::MatrixXd K, C;
  for (auto _ : st) {
    sim.forces().tensionLinearization(s, K, C);
    benchmark::DoNotOptimize(K.data());
  }
}

/// The gravity drop at the default accuracy for 2 s (_WeldMassiveLinks and _Rosenbrock on
/// human-sized models: 0.01 s, they are ~50x slower): time per step and
/// evaluation, evaluations per step, rejected steps and the real-time factor.
void BM_GravityDrop(benchmark::State& st, const Case* c) {
  somato::SimulationOptions opt = optionsOf(c);
  opt.report_interval_s = 0.01;
  const bool slow = c->variant == Variant::WeldMassiveLinks || c->variant == Variant::Rosenbrock;
  const double duration = slow && c->name.rfind("human", 0) == 0 ? 0.01 : 2.0;
  double steps = 0, rejected = 0, evals = 0, wall = 0, cpu = 0, runs = 0;
  for (auto _ : st) {
    st.PauseTiming();
    somato::Simulation sim(c->model, opt);
    somato::SimulationRecord rec;
    st.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    const somato::SimulationReport s = sim.run(duration, rec);
    cpu += double(std::clock() - c0) / CLOCKS_PER_SEC;
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    steps += s.steps;
    rejected += s.rejected_steps;
    evals += static_cast<double>(s.evaluations);
    runs += 1;
    if (!s.status.ok()) st.SkipWithError(s.status.message.c_str());
  }
  st.counters["sim_s"] = duration;
  st.counters["steps_per_sim_s"] = steps / runs / duration;
  st.counters["rejected_per_sim_s"] = rejected / runs / duration;
  st.counters["evals_per_step"] = evals / steps;
  st.counters["us_per_step_cpu"] = 1e6 * cpu / steps;
  st.counters["us_per_eval_cpu"] = 1e6 * cpu / evals;
  st.counters["realtime_factor"] = duration * runs / wall;
  st.counters["realtime_factor_cpu"] = duration * runs / cpu;  // process CPU time
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  const fs::path models = fs::path(SOMATO_SOURCE_DIR) / "models";
  for (const char* name : {"arm_biceps.xml", "leg_cartilage.xml", "human53.xml"}) {
    const fs::path f = models / name;
    if (!fs::exists(f)) continue;
    try {
      Case c{f.stem().string(), somato::loadModel(f.string()), {}};
      if (c.name == "human53" && c.model.fixed_bodies.empty() && c.model.findBody("head") >= 0)
        c.fixed = {"head"};
      somato::Simulation probe(c.model);  // must build
      cases().push_back(std::move(c));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skipping %s: %s\n", f.c_str(), e.what());
    }
  }
  cases().push_back(
      {"human_sized", somato::test::makeRandomModel(somato::test::humanSizedSpec(), 53), {}});
  const size_t n = cases().size();
  for (size_t k = 0; k < n; ++k)
    for (Variant v :
         {Variant::WeldMassiveLinks, Variant::RKMersonNoToeNoDragBound, Variant::RKMerson,
          Variant::NoToe, Variant::NoDragBound, Variant::Rosenbrock}) {
      Case b = cases()[k];
      b.variant = v;
      cases().push_back(std::move(b));
    }
  for (const Case& c : cases()) {
    const std::string suffix = std::string(suffixOf(c.variant)) + c.name;
    const bool full = c.variant == Variant::Default || c.variant == Variant::WeldMassiveLinks;
    if (full) {
      if (c.variant == Variant::Default)
        benchmark::RegisterBenchmark(("BM_TensionLinearization" + suffix).c_str(),
                                     BM_TensionLinearization, &c);
      benchmark::RegisterBenchmark(("BM_ForceAndAcceleration" + suffix).c_str(),
                                   BM_ForceAndAcceleration, &c);
      benchmark::RegisterBenchmark(("BM_ForceAndAccelerationNewPose" + suffix).c_str(),
                                   BM_ForceAndAccelerationNewPose, &c);
      benchmark::RegisterBenchmark(("BM_AccelerationNoWires" + suffix).c_str(),
                                   BM_AccelerationNoWires, &c);
      benchmark::RegisterBenchmark(("BM_WireForcesOnly" + suffix).c_str(), BM_WireForcesOnly, &c);
    }
    benchmark::RegisterBenchmark(("BM_GravityDrop" + suffix).c_str(), BM_GravityDrop, &c)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
