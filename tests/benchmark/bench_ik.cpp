// Marker inverse kinematics per frame on human53, warm-started over a smooth synthetic motion
// (markers from forward kinematics, 1 mm noise): our damped Newton / Levenberg-Marquardt, with
// and without ranges (target <= 1 ms median), and Simbody's Assembler (the baseline) on the
// same frames in the same run. Cases:
//   (none)     human53's own markers (58: Plug-in-Gait and landmarks), the determined joints
//              (default of `somato ik`)
//   FullBody   the 49 markers of OpenSim's gait marker set mapped onto human53
//              (models/markers/opensim_gait.map.tsv: landmarks plus thigh, shank and upper-arm
//              clusters the map creates), the joints those markers determine
//   AllJoints  the same 49 markers, every joint with a marker beyond it (`--joints all`),
//              regularisation 1e-4
// The Assembler benchmarks of a case also report `speedup_vs_gn` = their median / the median of
// GN with ranges of the same case (run first, same process).
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/marker_map.h>
#include <somato/plugin/kinematics/marker_ik.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <map>
#include <random>

namespace {

/// human53; with `opensim_markers`, plus the markers models/markers/opensim_gait.map.tsv
/// creates (clusters on thighs, shanks and upper arms), and `names` the map's model markers.
somato::Model human53(bool opensim_markers, std::vector<std::string>& names) {
  const std::string dir = SOMATO_SOURCE_DIR;
  somato::Model m = somato::loadModel(dir + "/models/human53.xml");
  if (!opensim_markers) {
    for (const somato::Marker& k : m.markers) names.push_back(k.name);
    return m;
  }
  const somato::MarkerMap map = somato::readMarkerMap(dir + "/models/markers/opensim_gait.map.tsv");
  somato::addMapMarkers(m, map);
  for (const somato::MarkerMapEntry& e : map.entries) names.push_back(e.model);
  return m;
}

struct Data {
  std::vector<std::string> names, joints;  // (names first: filled while `sys` is built)
  somato::SomatoSystem sys;
  std::vector<Eigen::MatrixX3d> frames;
  std::vector<Eigen::VectorXd> truth;
  explicit Data(bool opensim_markers) : sys(human53(opensim_markers, names)) {
    // The joints the observed markers determine (a model with only those markers).
    somato::Model observed = sys.model();
    observed.markers.clear();
    for (const std::string& n : names)
      observed.markers.push_back(sys.model().markers[sys.model().findMarker(n)]);
    joints = somato::determinedJoints(somato::SomatoSystem(observed));
    somato::MarkerIk ik(sys, names);
    const somato::Topology& topo = sys.topology();
    std::mt19937 rng(5);
    std::normal_distribution<double> N(0, 0.001);
    const Eigen::VectorXd c0 = somato::defaultCoordinates(sys.model(), topo);
    for (int f = 0; f < 200; ++f) {  // 2 s at 100 Hz: walking-like hip/knee/arm swing
      const double t = 0.01 * f, w = 2 * M_PI;
      Eigen::VectorXd c = c0;
      c[topo.findCoordinate("pelvis.px")] = 1.2 * t;
      c[topo.findCoordinate("hip_r.rz")] = 0.2 + 0.4 * std::sin(w * t);
      c[topo.findCoordinate("hip_l.rz")] = 0.2 - 0.4 * std::sin(w * t);
      c[topo.findCoordinate("knee_r.rz")] = -0.6 + 0.5 * std::sin(w * t + 1);
      c[topo.findCoordinate("knee_l.rz")] = -0.6 - 0.5 * std::sin(w * t + 1);
      c[topo.findCoordinate("glenohumeral_r.rz")] = -0.3 * std::sin(w * t);
      c[topo.findCoordinate("glenohumeral_l.rz")] = 0.3 * std::sin(w * t);
      c[topo.findCoordinate("elbow_r.rz")] = 0.5;
      c[topo.findCoordinate("elbow_l.rz")] = 0.5;
      truth.push_back(c);
      SimTK::State s = sys.makeDefaultState();
      sys.setCoordinates(s, c);
      sys.system().realize(s, SimTK::Stage::Position);
      Eigen::MatrixX3d o = ik.markerPositions(s);
      for (int i = 0; i < o.rows(); ++i)
        for (int k = 0; k < 3; ++k) o(i, k) += N(rng);
      frames.push_back(o);
    }
  }
};

Data& data(bool extra_markers) {
  static Data pig(false), full(true);
  return extra_markers ? full : pig;
}

enum class Case { PlugInGait, FullBody, AllJoints };

/// Median per-frame CPU time (us) of GN with ranges per case, for the Assembler's ratio.
std::map<Case, double>& gnMedian() {
  static std::map<Case, double> m;
  return m;
}

void run(benchmark::State& bs, somato::IkSolver solver, bool ranges = true,
         Case which = Case::PlugInGait) {
  Data& d = data(which != Case::PlugInGait);
  somato::IkOptions opt;
  opt.solver = solver;
  if (which == Case::AllJoints)
    opt.regularization = 1e-4;  // every marked joint (joints empty)
  else
    opt.joints = d.joints;
  opt.respect_ranges = ranges;
  somato::MarkerIk ik(d.sys, d.names, opt);
  SimTK::State s = d.sys.makeDefaultState();
  d.sys.setCoordinates(s, d.truth[0]);
  ik.solveFrame(d.frames[0], s);
  size_t f = 1;
  double iters = 0, rms = 0;
  long n = 0;
  std::vector<double> cpu_us;  // per frame: thread CPU time of solveFrame
  auto now = [] {
    timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return 1e6 * t.tv_sec + 1e-3 * t.tv_nsec;
  };
  for (auto _ : bs) {
    const double t0 = now();
    const somato::IkFrameResult r = ik.solveFrame(d.frames[f], s);
    cpu_us.push_back(now() - t0);
    iters += r.iterations;
    rms += r.rms_error_m;
    ++n;
    if (++f == d.frames.size()) {  // restart the motion (a jump back: one cold-ish frame)
      f = 1;
      bs.PauseTiming();
      d.sys.setCoordinates(s, d.truth[0]);
      ik.solveFrame(d.frames[0], s);
      bs.ResumeTiming();
    }
  }
  bs.counters["iterations"] = iters / std::max(1L, n);
  bs.counters["rms_mm"] = 1000 * rms / std::max(1L, n);
  bs.counters["dof"] = ik.solvedDofCount();
  bs.counters["markers"] = static_cast<double>(d.names.size());
  std::nth_element(cpu_us.begin(), cpu_us.begin() + cpu_us.size() / 2, cpu_us.end());
  const double median = cpu_us.empty() ? 0 : cpu_us[cpu_us.size() / 2];
  bs.counters["median_frame_cpu_us"] = median;
  if (solver == somato::IkSolver::GaussNewton && ranges) gnMedian()[which] = median;
  if (solver == somato::IkSolver::Assembler && gnMedian().count(which) && gnMedian()[which] > 0)
    bs.counters["speedup_vs_gn"] = median / gnMedian()[which];
}

using somato::IkSolver;
void BM_IkGaussNewton(benchmark::State& s) { run(s, IkSolver::GaussNewton); }
void BM_IkGaussNewtonNoRanges(benchmark::State& s) { run(s, IkSolver::GaussNewton, false); }
void BM_IkAssembler(benchmark::State& s) { run(s, IkSolver::Assembler); }
void BM_IkFullBodyGaussNewton(benchmark::State& s) {
  run(s, IkSolver::GaussNewton, true, Case::FullBody);
}
void BM_IkFullBodyAssembler(benchmark::State& s) {
  run(s, IkSolver::Assembler, true, Case::FullBody);
}
void BM_IkAllJointsGaussNewton(benchmark::State& s) {
  run(s, IkSolver::GaussNewton, true, Case::AllJoints);
}
void BM_IkAllJointsAssembler(benchmark::State& s) {
  run(s, IkSolver::Assembler, true, Case::AllJoints);
}
BENCHMARK(BM_IkGaussNewtonNoRanges)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IkGaussNewton)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IkAssembler)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IkFullBodyGaussNewton)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IkFullBodyAssembler)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IkAllJointsGaussNewton)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IkAllJointsAssembler)->Unit(benchmark::kMillisecond)->Iterations(20);

}  // namespace

BENCHMARK_MAIN();
