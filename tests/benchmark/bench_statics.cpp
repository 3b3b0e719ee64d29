// Speed of the static equilibrium solve (plugin/dynamics/statics.h): human53 hanging from its head,
// from the default pose to max |g| <= 1e-9 W * 1 m, with the default smoothing continuation of
// the wire law (StaticsOptions::smoothing_widths_m) against the baseline in the same run, the
// exact law from the start (no continuation). Each benchmark iteration is one whole solve
// (solver construction excluded); counters: Newton iterations, gradient evaluations, and the
// iterations per stage. Report medians of CPU time (the machine is shared).
//
//   bench_statics --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <somato/core/model/model_xml.h>
#include <somato/plugin/dynamics/statics.h>

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <string>

namespace {

using namespace somato;

Model& human53() {
  static Model m;
  return m;
}

void BM_StaticsHuman53(benchmark::State& bs, bool continuation) {
  StaticsOptions o;
  o.fixed_bodies = {"head"};
  if (!continuation) o.smoothing_widths_m.clear();
  const StaticSolver solver(human53(), o);
  StaticsWorkspace ws(solver);
  StaticsReport st;
  for (auto _ : bs) {
    SimTK::State s = solver.makeDefaultState();
    st = solver.solve(s, ws);
    benchmark::DoNotOptimize(st.max_gradient);
  }
  if (!st.status.ok()) bs.SkipWithError(st.status.message.c_str());
  bs.counters["iterations"] = st.iterations;
  bs.counters["gradient_evaluations"] = st.gradient_evaluations;
  for (size_t k = 0; k < st.stage_iterations.size(); ++k)
    bs.counters["stage" + std::to_string(k)] = st.stage_iterations[k];
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path f =
      std::filesystem::path(SOMATO_SOURCE_DIR) / "models" / "human53.xml";
  try {
    human53() = loadModel(f.string());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skipping: %s: %s\n", f.c_str(), e.what());
    return 0;
  }
  benchmark::RegisterBenchmark("BM_StaticsHuman53/continuation", BM_StaticsHuman53, true)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(1)
      ->MeasureProcessCPUTime();
  benchmark::RegisterBenchmark("BM_StaticsHuman53_Baseline/exact_law", BM_StaticsHuman53, false)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(1)
      ->MeasureProcessCPUTime();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
