// Inverse dynamics per frame (target <= 50 us on a human-sized model) and the virtual-link
// pose solve per frame. Baselines in the same run: Simbody's forward dynamics
// (realize(Acceleration)) on the same state; for human53's virtual links, the Simbody
// realizations a frame cannot avoid (q and u written, Position and Velocity realized twice).
// On the CMU 10_01 kick (human53, 109 frames; tests/integration/kick_motion.h, only when
// ../shared/data is present): inverse dynamics per frame of the real motion, with and without
// the state update and realization to Velocity it needs; per-frame thread-CPU medians.
#include "../integration/kick_motion.h"

#include <somato/core/model/model_xml.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include <benchmark/benchmark.h>

#include "random_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <random>
#include <vector>

namespace {

somato::Model humanSized() {
  return somato::test::makeRandomModel(somato::test::humanSizedSpec(), 1);
}

struct Fixture {
  somato::SomatoSystem sys;
  SimTK::State state;
  Eigen::VectorXd q0, u, udot;
  explicit Fixture(somato::SystemOptions options = {}) : sys(humanSized(), options) {
    state = sys.makeDefaultState();
    q0 = sys.getCoordinates(state);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> U(-1, 1);
    u.resize(sys.ndof());
    udot.resize(sys.ndof());
    for (int d = 0; d < sys.ndof(); ++d) {
      u[d] = U(rng);
      udot[d] = 5 * U(rng);
    }
    Eigen::VectorXd q = q0;
    for (int i = 0; i < q.size(); ++i) q[i] += 0.1 * U(rng);
    sys.setCoordinates(state, q);
    sys.setSpeeds(state, u);
    sys.system().realize(state, SimTK::Stage::Velocity);
  }
};

void BM_InverseDynamics(benchmark::State& st) {
  Fixture fx;
  somato::InverseDynamics id(fx.sys);
  Eigen::VectorXd tau;
  for (auto _ : st) {
    id.compute(fx.state, fx.udot, {}, tau);
    benchmark::DoNotOptimize(tau.data());
  }
  st.counters["ndof"] = fx.sys.ndof();
}
BENCHMARK(BM_InverseDynamics)->Unit(benchmark::kMicrosecond);

// (Forward dynamics needs mass on the virtual links: 0.01 kg each here.)
void BM_ForwardDynamicsBaseline(benchmark::State& st) {
  somato::SystemOptions options;
  options.virtual_link_mass_kg = 0.01;
  Fixture fx(options);
  for (auto _ : st) {
    fx.state.invalidateAllCacheAtOrAbove(SimTK::Stage::Dynamics);
    fx.sys.system().realize(fx.state, SimTK::Stage::Acceleration);
    benchmark::DoNotOptimize(fx.state.getUDot()[0]);
  }
}
BENCHMARK(BM_ForwardDynamicsBaseline)->Unit(benchmark::kMicrosecond);

// One frame of a smooth motion: skeleton moved by a small step, links warm-started from the
// previous frame, then poses and speeds.
void BM_VirtualLinkSolvePerFrame(benchmark::State& st) {
  Fixture fx;
  somato::VirtualLinkOptions options;
  options.max_iterations = static_cast<int>(st.range(0));  // Newton iterations per start
  somato::VirtualLinkBalance vl(fx.sys, options);
  somato::VirtualLinkWorkspace ws(vl);
  const somato::Topology& topo = fx.sys.topology();
  Eigen::VectorXd q = fx.sys.getCoordinates(fx.state);
  const somato::VirtualLinkReport s0 = vl.solvePoses(fx.state, ws);
  // A random model's links may hang on one or two random wires: say what did not converge.
  std::fprintf(stderr, "max_iterations %d, first (cold) frame: %d iterations, %d restarts, %s\n",
               options.max_iterations, s0.iterations, s0.restarts,
               s0.ok() ? "converged" : s0.status.message.c_str());
  int frame = 0, failed = 0, iterations = 0;
  for (auto _ : st) {
    st.PauseTiming();
    Eigen::VectorXd qs = fx.sys.getCoordinates(fx.state);
    const double t = 0.01 * (++frame);
    for (const somato::Link& L : topo.links)
      if (!L.is_virtual)
        for (int i = 0; i < L.coord_count; ++i)
          qs[L.coord_offset + i] = q[L.coord_offset + i] + 0.05 * std::sin(t + i);
    fx.sys.setCoordinates(fx.state, qs);
    st.ResumeTiming();
    const somato::VirtualLinkReport s = vl.solvePoses(fx.state, ws);
    fx.sys.setSpeeds(fx.state, fx.u);
    vl.solveSpeeds(fx.state, ws);
    failed += s.ok() ? 0 : 1;
    iterations += s.iterations;
  }
  st.counters["nonconverged_frames"] = failed;
  st.counters["mean_iterations"] = frame ? double(iterations) / frame : 0;
  st.counters["links"] = vl.count();
}
BENCHMARK(BM_VirtualLinkSolvePerFrame)->Arg(100)->Arg(300)->Unit(benchmark::kMicrosecond);

// human53 (28 virtual links) over a smooth large-range motion like `somato motion synth`:
// every skeletal coordinate oscillates about the middle of its range with 0.4 of the range
// (else 0.3 rad / 0.02 m), 0.4-1.0 Hz, 100 frames per second; links warm-started from the
// previous frame; poses then speeds.
struct Human53 {
  somato::SomatoSystem sys;
  SimTK::State state;
  Eigen::VectorXd centre, amplitude, omega, phase;
  Human53() : sys(somato::loadModel(std::string(SOMATO_SOURCE_DIR) + "/models/human53.xml")) {
    state = sys.makeDefaultState();
    const somato::Topology& topo = sys.topology();
    centre = somato::defaultCoordinates(sys.model(), topo);
    amplitude = omega = phase = Eigen::VectorXd::Zero(topo.ncoord);
    for (const somato::Link& L : topo.links) {
      if (L.is_virtual) continue;
      const somato::Joint& J = sys.model().joints[L.joint];
      for (int k = 0; k < L.coord_count; ++k) {
        const int i = L.coord_offset + k;
        const std::string coord = topo.coordinate_names[i].substr(J.name.size() + 1);
        amplitude[i] = coord[0] == 'p' ? 0.02 : 0.3;
        for (const somato::CoordinateRange& r : J.ranges)
          if (r.coordinate == coord)
            centre[i] = 0.5 * (r.min + r.max), amplitude[i] = 0.4 * (r.max - r.min);
        omega[i] = 2 * M_PI * (0.4 + 0.15 * (i % 5));
        phase[i] = 0.9 * i;
      }
    }
  }
  // Simbody q and u of the skeleton at time t (links' entries untouched in `q`).
  void frame(double t, SimTK::Vector& q, SimTK::Vector& u) {
    Eigen::VectorXd c = sys.getCoordinates(state);
    for (const somato::Link& L : sys.topology().links)
      if (!L.is_virtual)
        for (int k = 0; k < L.coord_count; ++k) {
          const int i = L.coord_offset + k;
          c[i] = centre[i] + amplitude[i] * std::sin(omega[i] * t + phase[i]);
        }
    SimTK::State tmp = state;
    sys.setCoordinates(tmp, c);
    q = tmp.getQ();
    u = SimTK::Vector(tmp.getNU(), 0.0);
    for (int d = 0; d < tmp.getNU(); ++d) u[d] = 0.5 * std::cos(t + d);
  }
};

void BM_VirtualLinksHuman53PosesAndSpeeds(benchmark::State& st) {
  Human53 h;
  somato::VirtualLinkBalance vl(h.sys);
  somato::VirtualLinkWorkspace ws(vl);
  const somato::Topology& topo = h.sys.topology();
  SimTK::Vector q, u;
  int frame = 0, failed = 0, iterations = 0;
  for (auto _ : st) {
    st.PauseTiming();
    h.frame(0.01 * frame++, q, u);
    SimTK::Vector qs = h.state.getQ();
    for (const somato::Link& L : topo.links) {
      if (L.is_virtual) continue;
      const SimTK::MobilizedBody& mb = h.sys.mobilizedBody(&L - &topo.links[0]);
      for (int i = mb.getFirstQIndex(h.state); i < mb.getFirstQIndex(h.state) + mb.getNumQ(h.state);
           ++i)
        qs[i] = q[i];
    }
    st.ResumeTiming();
    h.state.updQ() = qs;
    const somato::VirtualLinkReport s = vl.solvePoses(h.state, ws);
    h.state.updU() = u;
    vl.solveSpeeds(h.state, ws);
    failed += s.ok() ? 0 : 1;
    iterations += s.iterations;
  }
  st.counters["nonconverged_frames"] = failed;
  st.counters["mean_iterations"] = frame ? double(iterations) / frame : 0;
  st.counters["links"] = vl.count();
}
BENCHMARK(BM_VirtualLinksHuman53PosesAndSpeeds)->Unit(benchmark::kMicrosecond);

void BM_Human53RealizeBaseline(benchmark::State& st) {
  Human53 h;
  SimTK::Vector q, u;
  h.frame(0.37, q, u);
  for (auto _ : st) {
    for (int k = 0; k < 2; ++k) {
      h.state.updQ() = q;
      h.sys.system().realize(h.state, SimTK::Stage::Position);
    }
    for (int k = 0; k < 2; ++k) {
      h.state.updU() = u;
      h.sys.system().realize(h.state, SimTK::Stage::Velocity);
    }
    benchmark::DoNotOptimize(h.state.getU()[0]);
  }
}
BENCHMARK(BM_Human53RealizeBaseline)->Unit(benchmark::kMicrosecond);

double threadCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/// The kick frames (built once, on first use); null when the BVH is absent.
somato::test::RetargetedFrames* kick() {
  static std::unique_ptr<somato::test::RetargetedFrames> m;
  static bool tried = false;
  if (!tried) {
    tried = true;
    const std::string bvh = somato::test::kickBvhPath();
    if (!bvh.empty() && std::filesystem::exists(bvh))
      m = std::make_unique<somato::test::RetargetedFrames>(somato::test::makeKickFrames());
  }
  return m.get();
}

// One benchmark iteration = one pass over the kick's frames. with_realize: per frame the
// state's q and u are written and realized to Velocity (what a pipeline pays per frame besides
// the virtual links); else the states are realized beforehand and only compute() is timed.
// Counters: per-frame thread-CPU median (us) and the largest deviation from the tau_G the
// frames were built with (a check that the same problem is solved).
void kickInverseDynamics(benchmark::State& st, bool with_realize) {
  somato::test::RetargetedFrames* m = kick();
  if (!m) {
    st.SkipWithError("../shared/data/mocap_kick/cmu_bvh/cmu_10_01.bvh not found");
    return;
  }
  const somato::SomatoSystem& sys = *m->system;
  somato::InverseDynamics id(sys);
  // One state per frame, each realized in place (a copied State's cache entries are not
  // valid for Simbody: getCacheEntry throws "out of date").
  std::vector<SimTK::State> states(with_realize ? 0 : m->frames());
  for (int f = 0; f < static_cast<int>(states.size()); ++f) {
    states[f] = sys.makeDefaultState();
    states[f].updQ() = m->Q[f];
    states[f].updU() = m->U[f];
    sys.system().realize(states[f], SimTK::Stage::Velocity);
  }
  SimTK::State state = sys.makeDefaultState();
  Eigen::VectorXd tau;
  std::vector<double> cpu;
  double worst = 0;
  for (auto _ : st) {
    for (int f = 0; f < m->frames(); ++f) {
      const double c0 = threadCpuSeconds();
      if (with_realize) {
        state.updQ() = m->Q[f];
        state.updU() = m->U[f];
        sys.system().realize(state, SimTK::Stage::Velocity);
        id.compute(state, m->udot[f], {}, tau);
      } else {
        id.compute(states[f], m->udot[f], {}, tau);
      }
      cpu.push_back(threadCpuSeconds() - c0);
      benchmark::DoNotOptimize(tau.data());
      worst = std::max(worst, (tau - m->tau_G[f]).cwiseAbs().maxCoeff() /
                                  (1 + m->tau_G[f].cwiseAbs().maxCoeff()));
    }
  }
  std::sort(cpu.begin(), cpu.end());
  st.counters["frame_median_cpu_us"] = 1e6 * cpu[cpu.size() / 2];
  st.counters["frames"] = m->frames();
  st.counters["ndof"] = sys.ndof();
  st.counters["max_rel_dev_tau"] = worst;
}

void BM_InverseDynamicsKick(benchmark::State& st) { kickInverseDynamics(st, false); }
BENCHMARK(BM_InverseDynamicsKick)->Unit(benchmark::kMillisecond);
void BM_InverseDynamicsKickWithRealize(benchmark::State& st) { kickInverseDynamics(st, true); }
BENCHMARK(BM_InverseDynamicsKickWithRealize)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
