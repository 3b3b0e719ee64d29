// Tests of the physiological preset of plugin/analysis.cpp on human53: the problem it builds
// (roles, bounds, series tendons, reserves, exact virtual-link rows, only the root residual)
// and what a frame gives (muscles within F_max, the balance on every distributed DOF, reserves
// = tau + J^T T, the passive tissues' nominal tensions = the path law, recomputed here).
#include <somato/core/model/failure_load.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/synthetic_motion.h>
#include <somato/core/paths/path_law.h>
#include <somato/plugin/analysis/analysis.h>
#include <somato/plugin/forces/forces.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>
#include <limits>
#include <string>

namespace somato {
namespace physiological_test {

AnalysisOptions physiological(DistributionFormulation f = DistributionFormulation::WeightedSquares,
                              DistributionSolver s = DistributionSolver::ActiveSet) {
  AnalysisOptions o;
  o.distribution.preset = DistributionPreset::Physiological;
  o.distribution.methods = {{"phys", f, s}};
  return o;
}

TEST(Physiological, ProblemOfHuman53) {
  SomatoSystem system(loadModel(test::modelPath("human53.xml")));
  const Model& model = system.model();
  const Topology& topo = system.topology();
  const Analysis analysis(system, physiological());
  const DistributionProblem& p = analysis.problem();
  const int nw = static_cast<int>(model.wires.size());
  const int nl = static_cast<int>(p.kind.size());
  ASSERT_EQ(static_cast<int>(p.role.size()), nl);
  ASSERT_EQ(static_cast<int>(p.series_with.size()), nl);
  // Only the root (the pelvis' free joint) is residual; thorax rows are distributed.
  ASSERT_EQ(analysis.residualDofs().size(), 6u);
  EXPECT_EQ(topo.dof_names[analysis.residualDofs()[0]], "pelvis.wx");
  const int thorax = topo.findDof("thorax.vy");
  ASSERT_GE(thorax, 0);
  EXPECT_GT(p.a_tau[thorax], 0);
  EXPECT_TRUE(std::isfinite(p.a_tau[thorax]));
  int muscles = 0, series = 0, passive = 0;
  for (int i = 0; i < nw; ++i) {
    const Wire& w = model.wires[i];
    if (w.kind == WireKind::Muscle) {
      ++muscles;
      EXPECT_EQ(p.role[i], PathRole::Criterion);
      EXPECT_EQ(p.upper_tension_N[i], *w.max_isometric_force_N) << w.name;
    } else if (w.kind == WireKind::Ligament) {
      ++passive;
      EXPECT_EQ(p.role[i], PathRole::Deviation) << w.name;
      EXPECT_TRUE(analysis.passivePaths()[i]);
      EXPECT_TRUE(std::isfinite(analysis.failureLoads()[i]) && analysis.failureLoads()[i] > 0);
    } else if (p.series_with[i] >= 0) {
      ++series;
      const Wire& m = model.wires[p.series_with[i]];
      EXPECT_EQ(m.name, w.muscle);
      // the tendon continues its muscle at a point fixed on a bone
      EXPECT_TRUE(w.points.front().body == m.points.back().body ||
                  w.points.back().body == m.points.front().body)
          << w.name;
    }
  }
  EXPECT_GT(muscles, 300);
  EXPECT_GT(series, 20);  // the distal tendons of the forearm and leg muscles
  EXPECT_GT(passive, 80);
  for (int i = nw; i < nl; ++i) EXPECT_EQ(p.role[i], PathRole::Deviation);
  // Virtual-link rows are exact but for the wrap reaction of a link on a bone (its
  // translational rows, cost (F / 100 N)^2); the root's rows are ignored, the others reserves.
  const double wrap = 1.0 / (p.w_residual * 100.0 * 100.0);
  int wrap_rows = 0;
  for (int j = 0; j < topo.ndof; ++j) {
    const Link& L = topo.links[topo.dof_link[j]];
    if (!L.is_virtual) continue;
    const bool on_bone = L.parent >= 0 && !topo.links[L.parent].is_virtual;
    if (on_bone && j - L.dof_offset >= 3) {
      EXPECT_DOUBLE_EQ(p.a_tau[j], wrap) << topo.dof_names[j];
      ++wrap_rows;
    } else {
      EXPECT_EQ(p.a_tau[j], std::numeric_limits<double>::infinity()) << topo.dof_names[j];
    }
  }
  EXPECT_GT(wrap_rows, 30);
  for (int j : analysis.residualDofs()) EXPECT_EQ(p.a_tau[j], 0.0);
  // A non-criterion form is refused.
  EXPECT_THROW(Analysis(system, physiological(DistributionFormulation::RelaxedQP)),
               std::invalid_argument);
}

TEST(Physiological, FramesOfHuman53KeepEveryPromise) {
  SomatoSystem system(loadModel(test::modelPath("human53.xml")));
  const Model& model = system.model();
  const Topology& topo = system.topology();
  const Analysis analysis(system, physiological());
  const DistributionProblem& p = analysis.problem();
  const SampledMotion m = SyntheticMotion(model, topo).sample(0.2, 50);
  const AnalysisInput input = analysis.prepare(m.time_s, m.coordinates, "synthetic");
  // Independent path laws, for the nominal tensions.
  StateWireKinematics kin0(system);
  SimTK::State s0 = system.makeDefaultState();
  system.system().realize(s0, SimTK::Stage::Position);
  kin0.computeLengths(s0);
  const std::vector<PathForceParameters> laws =
      resolveForceParameters(model, kin0.data().length_m);
  int frames = 0;
  const AnalysisResult r = analysis.run(input, [&](const FrameResult& f,
                                                   const AnalysisWorkspace& ws) {
    ASSERT_EQ(f.distribution_status[0].code, StatusCode::Ok) << f.distribution_status[0].message;
    const DistributionResult& d = f.distribution[0];
    const Eigen::VectorXd& T = d.tension_N;
    const WireKinematicsData& kd = ws.wireKinematics().data();
    const int nl = static_cast<int>(T.size());
    // Bounds and series ties.
    for (int i = 0; i < nl; ++i) {
      if (p.kind[i] == PathKind::PullOnly) {
        EXPECT_GE(T[i], -1e-9) << p.names[i];
      }
      if (model.wires.size() > static_cast<std::size_t>(i) &&
          model.wires[i].kind == WireKind::Muscle) {
        EXPECT_LE(T[i], p.max_force_N[i] * (1 + 1e-9)) << p.names[i];
      }
      if (p.series_with[i] >= 0) {
        EXPECT_DOUBLE_EQ(T[i], T[p.series_with[i]]) << p.names[i];
      }
    }
    // Reserves are tau + J^T T on the distributed DOFs, and exactly 0 on the link rows.
    const Eigen::VectorXd r_true = f.tau_G + kd.J.transpose() * T;
    const double scale = f.tau_G.norm();
    for (int j = 0; j < topo.ndof; ++j) {
      EXPECT_NEAR(d.residual[j], r_true[j], 1e-8 * scale) << topo.dof_names[j];
      if (std::isinf(p.a_tau[j])) {  // hard rows: exact; wrap reactions are reported
        EXPECT_LE(std::abs(r_true[j]), 1e-8 * scale) << topo.dof_names[j];
      }
    }
    EXPECT_LE(f.checks[0].balance_rel, 1e-8);
    // The objective with nominal tensions from the path law, recomputed here.
    DistributionProblem q = p;
    Eigen::VectorXd Ts = Eigen::VectorXd::Zero(nl);
    for (int i = 0; i < nl; ++i)
      if (analysis.passivePaths()[i])
        Ts[i] = passiveTension(laws[i], kd.length_m[i], kd.lengthening_speed_m_per_s[i]);
    Eigen::VectorXd tau_w = f.tau_G;
    for (int j : analysis.residualDofs()) tau_w[j] = 0;
    const DistributionMetrics e = evaluateDistribution(
        q, DistributionFormulation::WeightedSquares, kd.J, tau_w, Ts, T);
    EXPECT_NEAR(e.objective, d.objective, 1e-8 * (1 + std::abs(d.objective)));
    // The reported activation and failure counts.
    double act = 0;
    int over = 0;
    for (int i = 0; i < nl; ++i) {
      if (static_cast<std::size_t>(i) < model.wires.size() &&
          model.wires[i].kind == WireKind::Muscle)
        act = std::max(act, T[i] / p.max_force_N[i]);
      if (analysis.passivePaths()[i])
        over += (p.kind[i] == PathKind::FreeSign ? -T[i] : T[i]) > failureLoadN(model, i);
    }
    EXPECT_DOUBLE_EQ(f.checks[0].max_activation, act);
    EXPECT_EQ(f.checks[0].over_failure, over);
    ++frames;
  });
  EXPECT_EQ(frames, 11);
  EXPECT_EQ(r.distributions[0].failedFrames(), 0);
}

// Predicted contact on a treadmill: human53 standing at its neutral pose (every contact point
// on the floor y = 0) carried backwards at 1.13 m/s. On a still floor no point stands still
// and the floor decision says how the lowest points move; with the belt's velocity every
// frame has points standing still and the floor is found at y = 0.
TEST(Physiological, FloorOfAMotionOnATreadmill) {
  SomatoSystem system(loadModel(test::modelPath("human53.xml")));
  const Topology& topo = system.topology();
  const int n = 20;
  Eigen::VectorXd time_s(n);
  Eigen::MatrixXd q(n, topo.ncoord);
  const int px = topo.findCoordinate("pelvis.px");
  ASSERT_GE(px, 0);
  for (int f = 0; f < n; ++f) {
    time_s[f] = 0.01 * f;
    q.row(f) = defaultCoordinates(system.model(), topo).transpose();
    q(f, px) = -1.13 * time_s[f];
  }
  AnalysisOptions o = physiological();
  o.ground.predict = true;
  {
    const Analysis analysis(system, o);
    const AnalysisInput input = analysis.prepare(time_s, q, "belt");
    EXPECT_NE(input.floor_decision.find("no contact point stands still"), std::string::npos)
        << input.floor_decision;
    EXPECT_NE(input.floor_decision.find("median (-1.13, 0, 0) m/s"), std::string::npos)
        << input.floor_decision;
    EXPECT_NE(input.floor_decision.find("treadmill"), std::string::npos) << input.floor_decision;
  }
  o.ground.contact.floor_velocity_G_m_per_s = Vec3(-1.13, 0, 0);
  const Analysis analysis(system, o);
  const AnalysisInput input = analysis.prepare(time_s, q, "belt");
  EXPECT_NE(input.floor_decision.find("over the 20 of 20 frames"), std::string::npos)
      << input.floor_decision;
  EXPECT_EQ(input.floor_decision.find("treadmill"), std::string::npos) << input.floor_decision;
  EXPECT_NEAR(input.floor_height_m, 0, 1e-9);
}

}  // namespace physiological_test
}  // namespace somato
