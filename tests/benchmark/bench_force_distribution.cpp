// Speed of force distribution (docs/method.md section 5) over whole motions, warm-started frame to
// frame: somato's active-set relaxed QP and weighted squares against Ipopt on the same frames
// (ratio measured here), GLPK's simplex on the relaxed LP, Ipopt on the relaxed LP.
// Cases:
//   human53     models/human53.xml over 100 frames (1 s at 100 Hz) of the smooth synthetic
//               motion of `somato motion synth`, tau_G from Simbody's inverse dynamics
//               (tests/integration/human53_motion.h; free-joint rows are residuals, a_tau = 0)
//   kick        models/human53.xml over the CMU 10_01 kick (BVH 4.5-5.4 s, 109 frames at
//               120 Hz), retargeted and run through the `somato distribute` pipeline
//               (tests/integration/kick_motion.h: 6 Hz Butterworth, balanced virtual links,
//               Simbody inverse dynamics); only when ../shared/data is present
//   kick_physio the kick frames with the physiological problem (bounds, roles, hard rows, contacts)
//               (tests/integration/physiological_problem.h: muscles 0 <= T <= F_max, passive
//               tissue Deviation, reserves R_opt = 1 N m, virtual-link rows hard, root rows
//               ignored, 40 contact rows appended): weighted squares, cubes and min-max,
//               active set against Ipopt
//   human_sized the synthetic human-sized model (547 paths, 323 DOF, J 3.7x denser than
//               human53's) over 20 smoothly varying poses, torques a reachable part -J^T T(s)
//               plus an unreachable part
// Each benchmark iteration solves one whole pass over the sequence; the counters report the
// per-frame median solve time (ms), mean iterations and failures; the frames that failed in
// the first pass are listed with their reasons at the end.
#include "../integration/distribution_problems.h"
#include "../integration/human53_motion.h"
#include "../integration/kick_motion.h"
#include "../integration/physiological_problem.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace {

using namespace somato;

struct Sequence {
  std::string name;
  DistributionProblem problem;
  std::vector<SparseMatrixRM> J;
  std::vector<Eigen::VectorXd> tau;
  bool physiological = false;
};

std::vector<Sequence>& sequences() {
  static std::vector<Sequence> s;
  return s;
}

Sequence humanSizedSequence() {
  test::DistributionCase c = test::makeHumanSizedCase();
  Sequence q{"human_sized", c.problem, {}, {}};
  const int frames = 20;
  // torques: a smoothly varying mix of reachable (-J^T T*) and unreachable parts, the
  // paper's situation (exact equality often infeasible)
  const Eigen::VectorXd T0 = test::randomTensions(c.problem, 5, 200, 0.3);
  const Eigen::VectorXd T1 = test::randomTensions(c.problem, 6, 200, 0.3);
  const Eigen::VectorXd extra = test::randomTorques(c.ng(), 7, 5.0);
  for (int f = 0; f < frames; ++f) {
    const double s = static_cast<double>(f) / frames;
    q.J.push_back(c.jacobian(3, 0.25 * s, 0.8));
    const Eigen::VectorXd T = (1 - s) * T0 + s * T1;
    q.tau.push_back(-(q.J.back().transpose() * T) + std::sin(3 * s) * extra);
  }
  return q;
}

double threadCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/// Per-frame medians (CPU ms) of each benchmark of this run, for the ratios printed at the end.
std::map<std::string, double>& medians() {
  static std::map<std::string, double> m;
  return m;
}

/// Per benchmark: the objective of every frame of its first pass (NaN if not solved).
std::map<std::string, std::vector<double>>& objectives() {
  static std::map<std::string, std::vector<double>> m;
  return m;
}

/// Per benchmark: the frames that did not solve in its first pass, with status and reason.
std::map<std::string, std::vector<std::string>>& failedFrames() {
  static std::map<std::string, std::vector<std::string>> m;
  return m;
}

void run(benchmark::State& st, const Sequence* q, std::string name, DistributionFormulation f,
         DistributionSolver solver) {
  ForceDistributor fd(q->problem, f, solver);
  std::vector<double> times, cpu;
  double iterations = 0, worst_kkt = 0;
  int failures = 0, solves = 0, pass = 0;
  std::vector<std::string>& failed = failedFrames()[name];
  failed.clear();
  std::vector<double>& objective = objectives()[name];
  objective.clear();
  for (auto _ : st) {
    fd.resetWarmStart();  // every pass starts cold at frame 0, then warm frame to frame
    for (size_t k = 0; k < q->J.size(); ++k) {
      const double c0 = threadCpuSeconds();
      const DistributionResult& r = fd.solve(q->J[k], q->tau[k]);
      cpu.push_back(threadCpuSeconds() - c0);
      times.push_back(r.solve_time_s);
      iterations += r.iterations;
      failures += r.status.code != StatusCode::Ok;
      if (pass == 0 && r.status.code != StatusCode::Ok)
        failed.push_back("frame " + std::to_string(k) + ": " + r.status.str());
      if (pass == 0)
        objective.push_back(r.status.code == StatusCode::Ok ? r.objective : std::nan(""));
      worst_kkt = std::max(worst_kkt, r.kkt_residual);
      ++solves;
    }
    ++pass;
  }
  std::sort(times.begin(), times.end());
  std::sort(cpu.begin(), cpu.end());
  st.counters["frame_median_ms"] = 1e3 * times[times.size() / 2];
  st.counters["frame_median_cpu_ms"] = 1e3 * cpu[cpu.size() / 2];
  medians()[name] = 1e3 * cpu[cpu.size() / 2];
  st.counters["frame_max_ms"] = 1e3 * times.back();
  st.counters["mean_iterations"] = iterations / solves;
  st.counters["failures"] = failures;                                 // summed over all passes
  st.counters["failed_frames"] = static_cast<double>(failed.size());  // in the first pass
  st.counters["frames"] = static_cast<double>(q->J.size());
  if (solver == DistributionSolver::ActiveSet) st.counters["max_kkt"] = worst_kkt;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  namespace fs = std::filesystem;
  const fs::path human53 = fs::path(SOMATO_SOURCE_DIR) / "models" / "human53.xml";
  try {
    test::ModelMotionFrames m = test::makeModelMotionFrames(human53.string(), 100, 100);
    sequences().push_back({"human53", m.problem, std::move(m.J), std::move(m.tau)});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skipping human53: %s\n", e.what());
  }
  if (!test::kickBvhPath().empty() && fs::exists(test::kickBvhPath())) {
    try {
      test::RetargetedFrames m = test::makeKickFrames();
      const test::PhysiologicalSetup ps =
          test::physiologicalSetup(m.system->model(), m.system->topology(), m.J[0], 40);
      Sequence phys{"kick_physio", ps.problem, {}, m.tau, true};
      for (int k = 0; k < m.frames(); ++k) phys.J.push_back(test::withContactRows(ps, m.J[k], 0.1 * k));
      sequences().push_back({"kick", m.problem, std::move(m.J), std::move(m.tau)});
      sequences().push_back(std::move(phys));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skipping kick: %s\n", e.what());
    }
  } else {
    std::fprintf(stderr,
                 "skipping kick: ../shared/data/mocap_kick/cmu_bvh/cmu_10_01.bvh not found\n");
  }
  sequences().push_back(humanSizedSequence());
  using DF = DistributionFormulation;
  using DS = DistributionSolver;
  struct Method {
    const char* name;
    DF f;
    DS s;
    bool once;  // slow baseline: one pass only
    bool physiological = false;
  };
  const Method methods[] = {
      {"RelaxedQP_ActiveSet", DF::RelaxedQP, DS::ActiveSet, false},
      {"WeightedSquares_ActiveSet", DF::WeightedSquares, DS::ActiveSet, false},
      {"RelaxedQP_Ipopt", DF::RelaxedQP, DS::Ipopt, true},
      {"RelaxedLP_Glpk", DF::RelaxedLP, DS::Glpk, false},
      {"RelaxedLP_Ipopt", DF::RelaxedLP, DS::Ipopt, true},
      {"WeightedSquares_ActiveSet", DF::WeightedSquares, DS::ActiveSet, false, true},
      {"WeightedSquares_Ipopt", DF::WeightedSquares, DS::Ipopt, true, true},
      {"WeightedCubes_ActiveSet", DF::WeightedCubes, DS::ActiveSet, false, true},
      {"WeightedCubes_Ipopt", DF::WeightedCubes, DS::Ipopt, true, true},
      {"MinMax_ActiveSet", DF::MinMax, DS::ActiveSet, false, true},
      {"MinMax_Ipopt", DF::MinMax, DS::Ipopt, true, true},
  };
  for (const Sequence& q : sequences())
    for (const Method& m : methods) {
      if (m.physiological != q.physiological) continue;
      const std::string name = std::string(m.name) + "/" + q.name;
      auto* b = benchmark::RegisterBenchmark(("BM_" + name).c_str(), run, &q, name, m.f, m.s);
      b->Unit(benchmark::kMillisecond);
      if (m.once) b->Iterations(1);
    }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  const auto& med = medians();
  auto ratio = [&](const std::string& base, const std::string& fast) {
    if (med.count(base) && med.count(fast))
      std::printf("ratio %s / %s (per-frame CPU medians, this run): %.1f\n", base.c_str(),
                  fast.c_str(), med.at(base) / med.at(fast));
  };
  for (const Sequence& q : sequences()) {
    ratio("RelaxedQP_Ipopt/" + q.name, "RelaxedQP_ActiveSet/" + q.name);
    ratio("RelaxedLP_Ipopt/" + q.name, "RelaxedLP_Glpk/" + q.name);
    for (const char* c : {"WeightedSquares", "WeightedCubes", "MinMax"})
      ratio(std::string(c) + "_Ipopt/" + q.name, std::string(c) + "_ActiveSet/" + q.name);
  }
  // Same optimum as the reference, frame by frame (required: objective within 1e-8 relative).
  auto agreement = [&](const std::string& ref, const std::string& fast) {
    const auto& o = objectives();
    if (!o.count(ref) || !o.count(fast) || o.at(ref).size() != o.at(fast).size()) return;
    const std::vector<double>&a = o.at(fast), &b = o.at(ref);
    double worst = 0;
    int above = 0, compared = 0;
    for (size_t k = 0; k < a.size(); ++k) {
      if (!std::isfinite(a[k]) || !std::isfinite(b[k])) continue;
      ++compared;
      worst = std::max(worst, std::abs(a[k] - b[k]) / std::abs(b[k]));
      above += std::abs(a[k] - b[k]) > 1e-8 * std::abs(b[k]);
    }
    std::printf(
        "objective %s vs %s: %d frames compared, max relative difference %.2e, %d above 1e-8\n",
        fast.c_str(), ref.c_str(), compared, worst, above);
  };
  for (const Sequence& q : sequences()) {
    agreement("RelaxedQP_Ipopt/" + q.name, "RelaxedQP_ActiveSet/" + q.name);
    agreement("RelaxedLP_Ipopt/" + q.name, "RelaxedLP_Glpk/" + q.name);
    for (const char* c : {"WeightedSquares", "WeightedCubes", "MinMax"})
      agreement(std::string(c) + "_Ipopt/" + q.name, std::string(c) + "_ActiveSet/" + q.name);
  }
  for (const auto& [name, frames] : failedFrames()) {
    if (frames.empty()) continue;
    std::printf("%s: %zu frame(s) failed in the first pass\n", name.c_str(), frames.size());
    for (const std::string& f : frames) std::printf("  %s\n", f.c_str());
  }
  return 0;
}
