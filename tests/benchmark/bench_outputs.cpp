// The somatosensory outputs of one human53 frame (plugin/analysis/outputs.h; target <= 0.2 ms):
// every group (musculotendon units and fibres, strain, failure fractions, cartilages, joint
// reactions and contact forces, the twelve long-bone sections) from a frame that
// Analysis::analyzeFrame has analysed (balanced virtual links, pow2 distribution). Baseline in
// the same run: analyzeFrame itself on that frame (inverse dynamics, balance, distribution).
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/synthetic_motion.h>
#include <somato/plugin/analysis/outputs.h>

#include <benchmark/benchmark.h>

#include <string>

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
  for (auto _ : st) {
    outputs.compute(fx.ws, fx.out, 0, fx.in.udot, ows, row);
    benchmark::DoNotOptimize(row.values[0].data());
  }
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
