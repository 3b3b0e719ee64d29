// Speed of the wire kinematics: the full length Jacobian J on the bundled models and on a
// model of the reference human's size, against a generic station-Jacobian baseline.
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/kinematics.h>

#include "random_model.h"

#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>
#include <random>

namespace {

struct Case {
  std::string name;
  std::unique_ptr<somato::SomatoSystem> system;
};

std::vector<Case>& cases() {
  static std::vector<Case> all;
  return all;
}

SimTK::State randomState(const somato::SomatoSystem& sys, unsigned seed) {
  std::mt19937 rng(seed);
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd c = somato::defaultCoordinates(sys.model(), sys.topology());
  for (const somato::Link& L : sys.topology().links)
    if (L.type == somato::JointType::Ball || L.type == somato::JointType::Free)
      c.segment<3>(L.coord_offset) = somato::test::randomRotationVector(rng, 1.0);
  sys.setCoordinates(s, c);
  Eigen::VectorXd u = Eigen::VectorXd::Random(sys.ndof());
  sys.setSpeeds(s, u);
  sys.system().realize(s, SimTK::Stage::Velocity);
  return s;
}

void BM_WireJacobian(benchmark::State& st, const somato::SomatoSystem* sys) {
  somato::StateWireKinematics kin(*sys);
  const SimTK::State s = randomState(*sys, 1);
  for (auto _ : st) {
    kin.compute(s, true);
    benchmark::DoNotOptimize(kin.data().J.valuePtr());
  }
  st.counters["paths"] = kin.paths().size();
  st.counters["dof"] = sys->ndof();
  st.counters["nnz"] = static_cast<double>(kin.data().J.nonZeros());
}

void BM_WireLengths(benchmark::State& st, const somato::SomatoSystem* sys) {
  somato::StateWireKinematics kin(*sys);
  const SimTK::State s = randomState(*sys, 1);
  for (auto _ : st) {
    kin.computeLengths(s);
    benchmark::DoNotOptimize(kin.data().length_m.data());
  }
}

// Baseline: J from Simbody's station Jacobian of every path point (3 x N_G each), the way a
// code without the sparse path walk computes it.
void BM_StationJacobianBaseline(benchmark::State& st, const somato::SomatoSystem* sys) {
  somato::StateWireKinematics kin(*sys);
  const SimTK::State s = randomState(*sys, 1);
  const auto& matter = sys->matter();
  const int nl = kin.paths().size(), nd = sys->ndof();
  SimTK::Matrix J(nl, nd), Jp;
  for (auto _ : st) {
    J = 0;
    for (int i = 0; i < nl; ++i) {
      const auto& pts = kin.paths().points(i);
      std::vector<SimTK::Vec3> p(pts.size());
      for (size_t k = 0; k < pts.size(); ++k)
        p[k] = sys->mobilizedBody(pts[k].link)
                   .findStationLocationInGround(
                       s, SimTK::Vec3(pts[k].p_L_m.x(), pts[k].p_L_m.y(), pts[k].p_L_m.z()));
      for (size_t k = 0; k < pts.size(); ++k) {
        SimTK::Vec3 g(0);
        if (k > 0) g += (p[k] - p[k - 1]).normalize();
        if (k + 1 < pts.size()) g -= (p[k + 1] - p[k]).normalize();
        if (pts[k].link < 0) continue;
        matter.calcStationJacobian(
            s, sys->mobilizedBody(pts[k].link).getMobilizedBodyIndex(),
            SimTK::Vec3(pts[k].p_L_m.x(), pts[k].p_L_m.y(), pts[k].p_L_m.z()), Jp);
        for (int d = 0; d < nd; ++d) J(i, d) += g[0] * Jp(0, d) + g[1] * Jp(1, d) + g[2] * Jp(2, d);
      }
    }
    benchmark::DoNotOptimize(&J(0, 0));
  }
}

void BM_RealizePosition(benchmark::State& st, const somato::SomatoSystem* sys) {
  SimTK::State s = randomState(*sys, 1);
  for (auto _ : st) {
    s.invalidateAllCacheAtOrAbove(SimTK::Stage::Position);
    sys->system().realize(s, SimTK::Stage::Position);
    benchmark::ClobberMemory();
  }
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  // Bundled models (the repository's models/ folder, found from the source tree).
  const fs::path models = fs::path(SOMATO_SOURCE_DIR) / "models";
  std::vector<fs::path> files;
  if (fs::is_directory(models))
    for (const auto& e : fs::directory_iterator(models))
      if (e.path().extension() == ".xml") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    try {
      cases().push_back({f.stem().string(),
                         std::make_unique<somato::SomatoSystem>(somato::loadModel(f.string()))});
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skipping %s: %s\n", f.c_str(), e.what());
    }
  }
  cases().push_back(
      {"human_sized", std::make_unique<somato::SomatoSystem>(
                          somato::test::makeRandomModel(somato::test::humanSizedSpec(), 53))});
  for (const Case& c : cases()) {
    benchmark::RegisterBenchmark(("BM_WireJacobian/" + c.name).c_str(), BM_WireJacobian,
                                 c.system.get());
    benchmark::RegisterBenchmark(("BM_WireLengths/" + c.name).c_str(), BM_WireLengths,
                                 c.system.get());
    benchmark::RegisterBenchmark(("BM_StationJacobianBaseline/" + c.name).c_str(),
                                 BM_StationJacobianBaseline, c.system.get());
    benchmark::RegisterBenchmark(("BM_RealizePosition/" + c.name).c_str(), BM_RealizePosition,
                                 c.system.get());
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
