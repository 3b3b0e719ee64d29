// Speed of the ground-contact rows (plugin/contact/ground_contact.h) on human53 (8 contact
// points, 4 pyramid edges: 32 rows), per frame:
//   BM_GroundContactEvaluate/state   fillPoseGeometry from a realized state + rows, heights,
//                                    speeds and strengths
//   BM_GroundContactEvaluate/pose    the same from a ready PoseGeometry (what the pipeline has
//                                    after wire kinematics)
//   BM_GroundContactResolve          per-point, per-foot and total force, CoP, free moment
//   BM_GroundContactSolveRoot        the root's six rows distributed over the 32 unknowns
//                                    (weighted squares, active set, warm-started)
//   BM_StationJacobianBaseline       baseline: Simbody's calcStationJacobian for the 8 points
//
//   bench_ground_contact --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <somato/core/distribution/force_distribution.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/contact/ground_contact.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/system/convert.h>

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

namespace {

using namespace somato;

std::unique_ptr<SomatoSystem>& human53() {
  static std::unique_ptr<SomatoSystem> system;
  return system;
}

/// The default (standing) pose, realized to Velocity with small speeds.
SimTK::State standingState(const SomatoSystem& sys) {
  SimTK::State s = sys.makeDefaultState();
  sys.setSpeeds(s, Eigen::VectorXd::Constant(sys.ndof(), 1e-3));
  sys.system().realize(s, SimTK::Stage::Velocity);
  return s;
}

void BM_GroundContactEvaluate(benchmark::State& bs, bool from_state) {
  const SomatoSystem& sys = *human53();
  const GroundContact contact(sys);
  const SimTK::State s = standingState(sys);
  GroundContactFrame frame;
  contact.evaluate(s, frame);
  const PoseGeometry pose = frame.pose;
  const Eigen::VectorXd u = frame.u;
  for (auto _ : bs) {
    if (from_state)
      contact.evaluate(s, frame);
    else
      contact.evaluate(pose, u, frame);
    benchmark::DoNotOptimize(frame.rows.valuePtr());
  }
  bs.counters["rows"] = contact.edgeCount();
  bs.counters["nonzeros"] = static_cast<double>(frame.rows.nonZeros());
}

void BM_GroundContactResolve(benchmark::State& bs) {
  const SomatoSystem& sys = *human53();
  const GroundContact contact(sys);
  const SimTK::State s = standingState(sys);
  GroundContactFrame frame;
  contact.evaluate(s, frame);
  const Eigen::VectorXd x = Eigen::VectorXd::Constant(contact.edgeCount(), 20.0);
  GroundReaction g;
  for (auto _ : bs) {
    contact.resolve(frame, x, g);
    benchmark::DoNotOptimize(g.total.cop_G_m.data());
  }
}

void BM_GroundContactSolveRoot(benchmark::State& bs) {
  const SomatoSystem& sys = *human53();
  const GroundContact contact(sys);
  SimTK::State s = sys.makeDefaultState();
  sys.system().realize(s, SimTK::Stage::Velocity);
  GroundContactFrame frame;
  contact.evaluate(s, frame);
  InverseDynamics id(sys);
  Eigen::VectorXd tau;
  id.compute(s, Eigen::VectorXd::Zero(sys.ndof()), {}, tau);
  DistributionProblem problem;
  problem.kind.assign(contact.edgeCount(), PathKind::PullOnly);
  problem.max_force_N = contact.capacity_N();
  problem.a_tau = Eigen::VectorXd::Zero(sys.ndof());
  const Link& pelvis = sys.topology().links[sys.topology().findLink("pelvis")];
  for (int d = 0; d < 6; ++d) problem.a_tau[pelvis.dof_offset + d] = 1;
  problem.w_residual = 1e6;
  ForceDistributor fd(problem, DistributionFormulation::WeightedSquares,
                      DistributionSolver::ActiveSet);
  for (auto _ : bs) {
    const DistributionResult& r = fd.solve(frame.rows, tau);
    benchmark::DoNotOptimize(r.tension_N.data());
  }
}

void BM_StationJacobianBaseline(benchmark::State& bs) {
  const SomatoSystem& sys = *human53();
  const SimTK::State s = standingState(sys);
  SimTK::Array_<SimTK::MobilizedBodyIndex> bodies;
  SimTK::Array_<SimTK::Vec3> stations;
  for (const ContactPoint& p : sys.model().contact_points) {
    bodies.push_back(sys.mobilizedBody(sys.topology().findLink(p.body)).getMobilizedBodyIndex());
    stations.push_back(toSimTK(p.position_m));
  }
  SimTK::Matrix_<SimTK::Vec3> JS;
  for (auto _ : bs) {
    sys.matter().calcStationJacobian(s, bodies, stations, JS);
    benchmark::DoNotOptimize(&JS(0, 0));
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path f =
      std::filesystem::path(SOMATO_SOURCE_DIR) / "models" / "human53.xml";
  try {
    human53() = std::make_unique<SomatoSystem>(loadModel(f.string()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skipping: %s: %s\n", f.c_str(), e.what());
    return 0;
  }
  benchmark::RegisterBenchmark("BM_GroundContactEvaluate/state", BM_GroundContactEvaluate, true)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_GroundContactEvaluate/pose", BM_GroundContactEvaluate, false)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_GroundContactResolve", BM_GroundContactResolve)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_GroundContactSolveRoot", BM_GroundContactSolveRoot)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_StationJacobianBaseline", BM_StationJacobianBaseline)
      ->Unit(benchmark::kMicrosecond);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
