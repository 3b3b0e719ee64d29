// The somatosensory outputs of one human53 frame (plugin/analysis/outputs.h; target <= 0.2 ms):
// every group (musculotendon units and fibres, strain, failure fractions, cartilages, joint
// reactions and contact forces, the twelve long-bone sections) from a frame that
// Analysis::analyzeFrame has analysed (balanced virtual links, pow2 distribution). Baseline in
// the same run: analyzeFrame itself on that frame (inverse dynamics, balance, distribution).
// Counter allocations_per_frame: heap allocations (operator new, replaced in this program)
// per call of the outputs, after the first (0: allocation-free).
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/synthetic_motion.h>
#include <somato/plugin/analysis/outputs.h>

#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <string>

// Counts heap allocations; the replacements pair malloc with free.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
std::atomic<long> g_allocations{0};
}
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace {

struct Human53Frame {
  somato::SomatoSystem sys;
  somato::Analysis analysis;
  somato::AnalysisWorkspace ws;
  somato::FrameInput in;
  somato::FrameResult out;
  static somato::AnalysisOptions options() {
    somato::AnalysisOptions o;
    o.distribution.methods = {{"pow2", somato::DistributionFormulation::WeightedSquares,
                               somato::DistributionSolver::ActiveSet}};
    return o;
  }
  Human53Frame()
      : sys(somato::loadModel(std::string(SOMATO_SOURCE_DIR) + "/models/human53.xml")),
        analysis(sys, options()),
        ws(analysis) {
    const somato::SyntheticMotion motion(sys.model(), sys.topology());
    Eigen::VectorXd q1, u1;
    const double t = 0.3, h = 1e-3;
    motion.evaluate(t, in.q, in.u);
    motion.evaluate(t + h, q1, u1);
    in.udot = (u1 - in.u) / h;
    in.time_s = t;
    analysis.analyzeFrame(ws, in, out);
  }
};

void BM_OutputsHuman53(benchmark::State& st) {
  Human53Frame fx;
  const somato::SomatosensoryOutputs outputs(fx.analysis);
  somato::OutputsWorkspace ows(outputs);
  somato::OutputsFrame row(outputs);
  outputs.compute(fx.ws, fx.out, 0, fx.in.udot, ows, row);  // the first call
  const long before = g_allocations;
  long calls = 0;
  for (auto _ : st) {
    outputs.compute(fx.ws, fx.out, 0, fx.in.udot, ows, row);
    benchmark::DoNotOptimize(row.values[0].data());
    ++calls;
  }
  st.counters["allocations_per_frame"] =
      static_cast<double>(g_allocations - before) / static_cast<double>(calls);
  if (!fx.out.distribution_status[0].ok()) st.SkipWithError("the frame did not solve");
  int columns = 0;
  for (const Eigen::VectorXd& v : row.values) columns += static_cast<int>(v.size());
  st.counters["columns"] = columns;
  st.counters["sections"] = static_cast<double>(outputs.sections().size());
}
BENCHMARK(BM_OutputsHuman53)->Unit(benchmark::kMicrosecond);

void BM_AnalyzeFrameHuman53Baseline(benchmark::State& st) {
  Human53Frame fx;
  for (auto _ : st) {
    fx.analysis.analyzeFrame(fx.ws, fx.in, fx.out);
    benchmark::DoNotOptimize(fx.out.tau_G.data());
  }
}
BENCHMARK(BM_AnalyzeFrameHuman53Baseline)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
