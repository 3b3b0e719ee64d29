// Speed of importing OpenSim models (core/io/osim_import.h): gait2392 (12 bodies, 23
// coordinates, 92 muscles with 322 path points, 39 markers; 614 kB of XML) and arm26, from
// ../shared/data/opensim. Target: gait2392 in <= 50 ms.
#include <somato/core/io/osim_import.h>

#include "test_support.h"

#include <benchmark/benchmark.h>

#include <fstream>
#include <sstream>

namespace {

std::string sharedFile(const std::string& file) {
  const std::string dir = somato::test::sharedDataDir();
  return dir.empty() ? "" : dir + "/opensim/" + file;
}

// From the file: reading it, parsing the XML, building and validating the model.
void BM_ImportOsimFile(benchmark::State& st, const std::string& file) {
  const std::string path = sharedFile(file);
  if (path.empty()) {
    st.SkipWithError("../shared/data not found");
    return;
  }
  size_t muscles = 0;
  for (auto _ : st) {
    const somato::OsimImport in = somato::importOsim(path);
    muscles = in.model.wires.size();
    benchmark::DoNotOptimize(in.model.wires.data());
  }
  st.counters["wires"] = static_cast<double>(muscles);
}

// From a string in memory: the same without the file read.
void BM_ParseOsimText(benchmark::State& st, const std::string& file) {
  const std::string path = sharedFile(file);
  if (path.empty()) {
    st.SkipWithError("../shared/data not found");
    return;
  }
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const std::string xml = text.str();
  for (auto _ : st) {
    const somato::OsimImport m = somato::parseOsim(xml, path);
    benchmark::DoNotOptimize(m.model.wires.data());
  }
  st.counters["kB"] = xml.size() / 1000.0;
}

BENCHMARK_CAPTURE(BM_ImportOsimFile, gait2392, "gait2392_pipeline/subject01_simbody.osim")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ImportOsimFile, gait10dof18musc, "gait10dof18musc/subject01.osim")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ImportOsimFile, arm26, "arm26_tutorial/arm26.osim")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ParseOsimText, gait2392, "gait2392_pipeline/subject01_simbody.osim")
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
