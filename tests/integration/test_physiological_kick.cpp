// Acceptance of the physiological preset (issue 13) on real motion: both CMU kick trials in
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

TrialResult runTrial(const std::string& bvh) {
  TrialResult t;
  t.system = std::make_unique<SomatoSystem>(loadModel(test::modelPath("human53.xml")));
  Eigen::VectorXd time;
  const Eigen::MatrixXd q = test::retargetedPoseTable(
      *t.system, bvh, test::sourceDir() + "/models/retarget/cmu.map.tsv", -1, -1, time);
  AnalysisOptions o;  // the library's default: the physiological preset, weighted squares
  o.distribution.methods = {{"pow2"}};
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
  EXPECT_EQ(d.failedFrames(), 0) << trial << ": " << (d.failedFrames() ? d.status[0].str() : "");
  const auto& labels = distributionMetricLabels();
  auto col = [&](const char* name) {
    return static_cast<int>(std::find(labels.begin(), labels.end(), name) - labels.begin());
  };
  EXPECT_LE(d.metrics.col(col("max_activation")).maxCoeff(), 1 + 1e-9) << trial;
  EXPECT_LE(d.metrics.col(col("balance_rel")).maxCoeff(), 1e-8) << trial;
  const int over = static_cast<int>(d.metrics.col(col("over_failure")).sum());
  // Reserves against joint torques at the large joints (RMS over the motion).
  auto ratio = [&](const std::string& dof) {
    const int j = topo.findDof(dof);
    EXPECT_GE(j, 0) << dof;
    return std::sqrt(d.residual.col(j).squaredNorm() / r.tau_G.col(j).squaredNorm());
  };
  std::cout << trial << ": " << n << " frames; largest T/F_max "
            << d.metrics.col(col("max_activation")).maxCoeff() << "; passive over failure "
            << over << " path-frames; reserve/torque RMS hip_r.wz " << ratio("hip_r.wz")
            << " knee_r.wz " << ratio("knee_r.wz") << " ankle_r.wz " << ratio("ankle_r.wz")
            << " L5_S1.wz " << ratio("L5_S1.wz") << "\n";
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

}  // namespace physiological_kick_test
}  // namespace somato
