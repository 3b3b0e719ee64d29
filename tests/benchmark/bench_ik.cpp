// Marker inverse kinematics per frame on human53 with its 58 markers, warm-started
// over a smooth synthetic motion (markers from forward kinematics, 1 mm noise): our
// damped Newton / Levenberg-Marquardt, with and without ranges (target <= 1 ms median), and
// Simbody's Assembler (the baseline) on the same frames
// in the same run, for the determined joint set (default of `somato ik`).
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/marker_ik.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <random>

namespace {

struct Data {
  somato::SomatoSystem sys{
      somato::loadModel(std::string(SOMATO_SOURCE_DIR) + "/models/human53.xml")};
  std::vector<std::string> names, joints;
  std::vector<Eigen::MatrixX3d> frames;
  std::vector<Eigen::VectorXd> truth;
  Data() {
    for (const somato::Marker& m : sys.model().markers) names.push_back(m.name);
    joints = somato::determinedJoints(sys);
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

Data& data() {
  static Data d;
  return d;
}

void run(benchmark::State& bs, somato::IkSolver solver, bool ranges = true) {
  Data& d = data();
  somato::IkOptions opt;
  opt.solver = solver;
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
  std::nth_element(cpu_us.begin(), cpu_us.begin() + cpu_us.size() / 2, cpu_us.end());
  bs.counters["median_frame_cpu_us"] = cpu_us.empty() ? 0 : cpu_us[cpu_us.size() / 2];
}

void BM_IkGaussNewton(benchmark::State& s) { run(s, somato::IkSolver::GaussNewton); }
void BM_IkGaussNewtonNoRanges(benchmark::State& s) { run(s, somato::IkSolver::GaussNewton, false); }
void BM_IkAssembler(benchmark::State& s) { run(s, somato::IkSolver::Assembler); }
BENCHMARK(BM_IkGaussNewtonNoRanges)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IkGaussNewton)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IkAssembler)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
