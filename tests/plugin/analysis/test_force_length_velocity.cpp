// The physiological preset with active force-length-velocity (PhysiologicalOptions::
// force_length_velocity) on human53: each muscle's per-frame F_max is F_max fl fv cos(alpha)
// at its unit's length and speed (recomputed here from the wire kinematics and the coupled
// tendons), the tensions stay within it and are optimal (KKT) for it, max_activation is that
// of these capacities, and muscles given short optimal fibre lengths lose force away from them.
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/synthetic_motion.h>
#include <somato/core/paths/muscle_curves.h>
#include <somato/plugin/analysis/analysis.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>

namespace somato {
namespace force_length_velocity_test {

AnalysisOptions withFlv() {
  AnalysisOptions o;
  o.distribution.preset = DistributionPreset::Physiological;
  o.distribution.methods = {
      {"phys", DistributionFormulation::WeightedSquares, DistributionSolver::ActiveSet}};
  o.distribution.physiological.force_length_velocity = true;
  return o;
}

TEST(ForceLengthVelocity, CapacitiesFollowTheFibresAndBoundTheMuscles) {
  Model model = loadModel(test::modelPath("human53.xml"));
  // The first 40 muscles get a fibre half as long as their wire at the default pose (typical
  // of pennate leg and trunk muscles): their fl then departs from 1 as the joints move.
  std::vector<int> given;
  {
    SomatoSystem s0(model);
    StateWireKinematics kin(s0);
    SimTK::State st = s0.makeDefaultState();
    s0.system().realize(st, SimTK::Stage::Position);
    kin.computeLengths(st);
    for (std::size_t i = 0; i < model.wires.size() && given.size() < 40; ++i) {
      Wire& w = model.wires[i];
      if (w.kind != WireKind::Muscle) continue;
      w.optimal_fiber_length_m = 0.5 * kin.data().length_m[i];
      w.pennation_angle_rad = 0.2;
      given.push_back(static_cast<int>(i));
    }
  }
  SomatoSystem system(model);
  const Topology& topo = system.topology();
  const Analysis analysis(system, withFlv());
  const DistributionProblem& p = analysis.problem();
  int muscles = 0;
  for (const Wire& w : model.wires) muscles += w.kind == WireKind::Muscle;
  ASSERT_EQ(static_cast<int>(analysis.fiberMuscles().size()), muscles);
  int estimated = 0;
  for (const Analysis::FiberMuscle& fm : analysis.fiberMuscles()) estimated += fm.estimated;
  EXPECT_EQ(estimated, muscles - 40);

  const SampledMotion m = SyntheticMotion(model, topo).sample(0.2, 50);
  const AnalysisInput input = analysis.prepare(m.time_s, m.coordinates, "synthetic");
  double lowest_given = 1;
  int frames = 0;
  const AnalysisResult r = analysis.run(input, [&](const FrameResult& f,
                                                   const AnalysisWorkspace& ws) {
    ASSERT_EQ(f.distribution_status[0].code, StatusCode::Ok) << f.distribution_status[0].message;
    const WireKinematicsData& kd = ws.wireKinematics().data();
    const Eigen::VectorXd& T = f.distribution[0].tension_N;
    ASSERT_EQ(f.max_force_N.size(), p.max_force_N.size());
    double act = 0;
    for (const Analysis::FiberMuscle& fm : analysis.fiberMuscles()) {
      const int i = fm.path;
      // the unit: the muscle wire and every tendon coupled to it (Wire::muscle)
      double l = kd.length_m[i], v = kd.lengthening_speed_m_per_s[i];
      for (std::size_t t = 0; t < model.wires.size(); ++t)
        if (model.wires[t].kind == WireKind::Tendon &&
            model.wires[t].muscle == model.wires[i].name) {
          l += kd.length_m[t];
          v += kd.lengthening_speed_m_per_s[t];
        }
      MuscleCurveParams c = fm.params;
      const Wire& w = model.wires[i];
      if (w.optimal_fiber_length_m) {
        EXPECT_EQ(c.optimal_fiber_length_m, *w.optimal_fiber_length_m);
        EXPECT_EQ(c.pennation_angle_rad, 0.2);
      }
      const double cap = p.max_force_N[i] * muscleFiberState(c, l, v).capacity_fraction;
      EXPECT_NEAR(f.max_force_N[i], cap, 1e-12 * cap) << p.names[i];
      EXPECT_LE(T[i], cap * (1 + 1e-9)) << p.names[i];
      act = std::max(act, T[i] / cap);
      if (w.optimal_fiber_length_m)
        lowest_given = std::min(lowest_given, cap / p.max_force_N[i]);
    }
    EXPECT_DOUBLE_EQ(f.checks[0].max_activation, act);
    // optimal for the frame's capacities (the KKT measure uses the frame's F_max)
    EXPECT_LE(f.distribution[0].kkt_residual, 1e-6);
    ++frames;
  });
  EXPECT_EQ(frames, 11);
  EXPECT_EQ(r.distributions[0].failedFrames(), 0);
  ASSERT_EQ(r.max_force_N.rows(), 11);
  ASSERT_EQ(r.max_force_N.cols(), analysis.pathCount());
  // fibres at half their wire's length move far from their optimum: capacity falls well below 1
  EXPECT_LT(lowest_given, 0.8);
}

TEST(ForceLengthVelocity, WithoutEstimationOnlyMusclesWithFibresFollow) {
  Model model = loadModel(test::modelPath("arm_biceps.xml"));
  int first = -1;
  for (std::size_t i = 0; i < model.wires.size(); ++i)
    if (model.wires[i].kind == WireKind::Muscle) {
      first = static_cast<int>(i);
      model.wires[i].optimal_fiber_length_m = 0.12;
      break;
    }
  ASSERT_GE(first, 0);
  SomatoSystem system(model);
  AnalysisOptions o = withFlv();
  o.distribution.physiological.estimate_fiber_lengths = false;
  const Analysis analysis(system, o);
  ASSERT_EQ(analysis.fiberMuscles().size(), 1u);
  EXPECT_EQ(analysis.fiberMuscles()[0].path, first);
  EXPECT_FALSE(analysis.fiberMuscles()[0].estimated);
  // bad curve constants are refused
  AnalysisOptions bad = withFlv();
  bad.distribution.physiological.curves.lengthening_plateau = 0.9;
  EXPECT_THROW(Analysis(system, bad), std::invalid_argument);
}

}  // namespace force_length_velocity_test
}  // namespace somato
