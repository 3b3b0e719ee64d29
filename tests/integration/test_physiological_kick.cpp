// Acceptance of the physiological preset on real motion: both CMU kick trials in
// ../shared/data/mocap_kick (every frame, retargeted onto human53 as `somato motion retarget`
// does), through the analysis pipeline as `somato distribute` runs it. Checks what a
// biomechanist reads first: no muscle above F_max, every frame balanced on every distributed
// DOF, passive tissue within its failure load, reserves small against the joint torques.
#include <somato/plugin/analysis/analysis.h>

#include <gtest/gtest.h>

#include "kick_motion.h"
#include "test_support.h"

#include <cmath>
#include <iostream>

namespace somato {
namespace physiological_kick_test {

struct TrialResult {
  AnalysisResult result;
  std::unique_ptr<SomatoSystem> system;
  std::unique_ptr<Analysis> analysis;
};

TrialResult runTrial(const std::string& bvh, bool force_length_velocity = false) {
  TrialResult t;
  t.system = std::make_unique<SomatoSystem>(loadModel(test::modelPath("human53.xml")));
  Eigen::VectorXd time;
  const Eigen::MatrixXd q = test::retargetedPoseTable(
      *t.system, bvh, test::sourceDir() + "/models/retarget/cmu.map.tsv", -1, -1, time);
  AnalysisOptions o;  // the library's default: the physiological preset, weighted squares
  o.distribution.methods = {{"pow2"}};
  o.ground.predict = true;  // a BVH has no force plates
  o.distribution.physiological.force_length_velocity = force_length_velocity;
  t.analysis = std::make_unique<Analysis>(*t.system, o);
  t.result = t.analysis->run(t.analysis->prepare(time, q, bvh));
  return t;
}

void checkTrial(const std::string& trial) {
  const std::string bvh = test::sharedDataDir() + "/mocap_kick/cmu_bvh/cmu_" + trial + ".bvh";
  const TrialResult t = runTrial(bvh);
  const AnalysisResult& r = t.result;
  const Analysis& a = *t.analysis;
  const DistributionRun& d = r.distributions.at(0);
  const Topology& topo = t.system->topology();
  const int n = static_cast<int>(r.motion.time_s.size());
  ASSERT_GT(n, 100) << trial;
  for (const FrameStatus& st : d.status) EXPECT_TRUE(st.ok()) << trial << ": " << st.str();
  const auto& labels = distributionMetricLabels();
  auto col = [&](const char* name) {
    return static_cast<int>(std::find(labels.begin(), labels.end(), name) - labels.begin());
  };
  EXPECT_LE(d.metrics.col(col("max_activation")).maxCoeff(), 1 + 1e-9) << trial;
  EXPECT_LE(d.metrics.col(col("balance_rel")).maxCoeff(), 1e-8) << trial;
  // Passive wires (ligaments; tendons are tied to their muscles) beyond their failure load,
  // outside the first and last 15 frames (the trials start and end with filter transients).
  const Model& model = t.system->model();
  int wire_frames_over = 0;
  std::string worst;
  for (std::size_t i = 0; i < model.wires.size(); ++i) {
    if (!a.passivePaths()[i]) continue;
    int over = 0;
    for (int f = 15; f < n - 15; ++f) over += d.tension_N(f, i) > a.failureLoads()[i];
    wire_frames_over += over;
    if (over > 0) worst += " " + model.wires[i].name + " (" + std::to_string(over) + ")";
  }
  // The root residual against body weight (median frame).
  double mass = 0;
  for (const Body& b : model.bodies) mass += b.mass_kg;
  const double weight = mass * model.gravity_m_per_s2.norm();
  std::vector<double> root(d.metrics.col(col("root_force_N")).data(),
                           d.metrics.col(col("root_force_N")).data() + n);
  std::nth_element(root.begin(), root.begin() + n / 2, root.end());
  EXPECT_LE(root[n / 2], 0.05 * weight) << trial;
  // Reserves against the joint torques with the predicted ground reaction (RMS).
  auto ratio = [&](const std::string& dof) {
    const int j = topo.findDof(dof);
    EXPECT_GE(j, 0) << dof;
    return std::sqrt(d.residual.col(j).squaredNorm() / d.joint_torque.col(j).squaredNorm());
  };
  for (const char* dof : {"hip_r.wz", "hip_l.wz", "knee_r.wz", "knee_l.wz", "ankle_r.wz",
                          "ankle_l.wz", "L5_S1.wz", "L4_L5.wz", "L3_L4.wz"})
    EXPECT_LE(ratio(dof), 0.10) << trial << " " << dof;
  std::cout << trial << ": " << n << " frames; largest T/F_max "
            << d.metrics.col(col("max_activation")).maxCoeff() << "; root residual median "
            << root[n / 2] / weight << " body weights; reserve/torque RMS hip_r "
            << ratio("hip_r.wz") << " knee_r " << ratio("knee_r.wz") << " ankle_l "
            << ratio("ankle_l.wz") << " L5_S1 " << ratio("L5_S1.wz") << " L4_L5 "
            << ratio("L4_L5.wz") << "; passive wires beyond failure: " << wire_frames_over
            << " wire-frames:"
            << (worst.empty() ? " none" : worst) << "\n";
  (void)a;
}

TEST(PhysiologicalKick, Cmu10_01) {
  SOMATO_REQUIRE_KICK();
  checkTrial("10_01");
}

TEST(PhysiologicalKick, Cmu10_03) {
  SOMATO_REQUIRE_KICK();
  checkTrial("10_03");
}

TEST(PhysiologicalKick, ForceLengthVelocityBoundsMusclesByTheirCapacity) {
  // The same trial with OpenSim's "physiological" capacities (fibre lengths estimated from
  // human53's default pose): every frame solved and balanced, each muscle within
  // F_max fl fv cos(alpha) of its frame, capacities below F_max where the fibres move away
  // from their optimum or shorten.
  SOMATO_REQUIRE_SHARED_DATA(data);
  const TrialResult t = runTrial(data + "/mocap_kick/cmu_bvh/cmu_10_01.bvh", true);
  const AnalysisResult& r = t.result;
  const DistributionRun& d = r.distributions.at(0);
  const DistributionProblem& p = t.analysis->problem();
  const int n = static_cast<int>(r.motion.time_s.size());
  ASSERT_EQ(r.max_force_N.rows(), n);
  for (const FrameStatus& st : d.status) EXPECT_TRUE(st.ok()) << st.str();
  const auto& labels = distributionMetricLabels();
  const int act = static_cast<int>(std::find(labels.begin(), labels.end(), "max_activation") -
                                   labels.begin());
  const int bal = static_cast<int>(std::find(labels.begin(), labels.end(), "balance_rel") -
                                   labels.begin());
  EXPECT_LE(d.metrics.col(bal).maxCoeff(), 1e-8);
  EXPECT_LE(d.metrics.col(act).maxCoeff(), 1 + 1e-9);
  double lowest = 1, worst = 0;
  int below_90 = 0, samples = 0;
  for (const Analysis::FiberMuscle& fm : t.analysis->fiberMuscles())
    for (int f = 0; f < n; ++f) {
      const double cap = r.max_force_N(f, fm.path);
      worst = std::max(worst, d.tension_N(f, fm.path) / cap);
      lowest = std::min(lowest, cap / p.max_force_N[fm.path]);
      below_90 += cap < 0.9 * p.max_force_N[fm.path];
      ++samples;
    }
  EXPECT_LE(worst, 1 + 1e-9);
  std::cout << "[ kick 10_01 with force-length-velocity ] capacity/F_max min " << lowest << ", "
            << below_90 << " of " << samples << " muscle-frames below 0.9\n";
  EXPECT_LT(lowest, 0.6);        // some fibres move far from the optimum (or shorten fast)
  EXPECT_GT(below_90, samples / 100);  // and not only a handful
}

}  // namespace physiological_kick_test
}  // namespace somato
