// `somato motion retarget` end to end: a CMU kick retargeted, then used by inverse dynamics and
// force distribution.
#include <somato/core/io/table.h>

#include <cmath>
#include <fstream>
#include <string>

#include "../core/motion/retarget_fixtures.h"
#include "test_support.h"

namespace somato {
namespace cmd_retarget_test {

using test::mapPath;

TEST(RetargetCli, OutputLoadsInInverseDynamicsAndDistribute) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::string dir = test::tempDir("retarget_cli");
  std::string out;
  const std::string cmd = test::somatoBinary() + " motion retarget --bvh " + data +
                          "/mocap_kick/cmu_bvh/cmu_10_03.bvh --map " + mapPath("cmu.map.tsv") +
                          " --model " + test::modelPath("human53.xml") + " --out " + dir +
                          "/q.sto --start 1.0 --end 1.2" + " --violations " + dir + "/v.tsv";
  ASSERT_EQ(test::run(cmd, &out), 0) << out;
  EXPECT_NE(out.find("25 frames"), std::string::npos) << out;
  const Table q = readSto(dir + "/q.sto");
  EXPECT_EQ(q.rows(), 25);
  EXPECT_NEAR(q.time_s[0], 1.0, 1e-5);  // frame 120 of 1/120 s (0.00833333 in the file)
  EXPECT_GE(q.findColumn("knee_r.rz"), 0);
  EXPECT_LT(q.findColumn("vl_quadriceps_r.rx"), 0);  // virtual links are left to the pipeline
  const std::string id = test::somatoBinary() + " inverse-dynamics --model " +
                         test::modelPath("human53.xml") + " --motion " + dir + "/q.sto --out " +
                         dir + "/id";
  ASSERT_EQ(test::run(id, &out), 0) << out;
  const Table tau = readSto(dir + "/id/tau.sto");
  EXPECT_EQ(tau.rows(), 25);
  // ... and in `somato distribute` (relaxed QP; exit 0 = every frame solved).
  const std::string dist = test::somatoBinary() + " distribute --model " +
                           test::modelPath("human53.xml") + " --motion " + dir +
                           "/q.sto --method qp --out " + dir + "/dist";
  ASSERT_EQ(test::run(dist, &out), 0) << out;
  EXPECT_EQ(readSto(dir + "/dist/tensions.sto").rows(), 25);
  // Bad map: the error names the file and line, exit status 1.
  const std::string bad = dir + "/bad.map.tsv";
  {
    std::ofstream(bad)
        << "axes +Z +Y -X\nunit 0.01\nroot hip pelvis\nbody pelvis hip\nbody femur_r rthigh\n";
  }
  const std::string cmd2 = test::somatoBinary() + " motion retarget --bvh " + data +
                           "/mocap_kick/cmu_bvh/cmu_10_03.bvh --map " + bad + " --model " +
                           test::modelPath("human53.xml") + " --out " + dir + "/q2.sto";
  EXPECT_EQ(test::run(cmd2, &out), 1) << out;
  EXPECT_NE(out.find(bad + ":5: BVH joint 'rthigh' is not in"), std::string::npos) << out;
}

// `somato distribute --grf predict` on a stretch of the kick: grf.sto (per foot force, centre
// of pressure, free moment) and tau_grf.sto are written; the predicted feet carry the body's
// weight plus its acceleration, and the reserves are tau_grf + J^T T (the root's row removed).
TEST(RetargetCli, DistributePredictsTheGroundReaction) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::string dir = test::tempDir("retarget_grf");
  std::string out;
  ASSERT_EQ(test::run(test::somatoBinary() + " motion retarget --bvh " + data +
                          "/mocap_kick/cmu_bvh/cmu_10_01.bvh --map " + mapPath("cmu.map.tsv") +
                          " --model " + test::modelPath("human53.xml") + " --out " + dir +
                          "/q.sto --start 1.0 --end 1.5",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(test::somatoBinary() + " distribute --model " +
                          test::modelPath("human53.xml") + " --motion " + dir +
                          "/q.sto --grf predict --out " + dir + "/d",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("ground contact: floor at"), std::string::npos) << out;
  const Table g = readSto(dir + "/d/grf.sto"), tg = readSto(dir + "/d/tau_grf.sto"),
              res = readSto(dir + "/d/residuals.sto");
  ASSERT_EQ(g.rows(), 61);
  for (const char* c : {"foot_r_fy", "foot_l_fy", "foot_r_copx", "foot_l_tn"})
    EXPECT_GE(g.findColumn(c), 0) << c;
  const double weight = 73.0 * 9.80665;  // human53's mass (kg) x g
  for (int f = 10; f < 51; f += 10) {
    const double fy = g.data(f, g.findColumn("foot_r_fy")) + g.data(f, g.findColumn("foot_l_fy"));
    EXPECT_GT(fy, 0.7 * weight) << f;  // quiet double stance before the kick
    EXPECT_LT(fy, 1.3 * weight) << f;
    EXPECT_GE(g.data(f, g.findColumn("foot_r_fy")), 0.0);
    EXPECT_GE(g.data(f, g.findColumn("foot_l_fy")), 0.0);
    // The root's residual force is small against the weight once the feet carry it.
    EXPECT_LT(std::abs(res.data(f, res.findColumn("pelvis.vy"))), 0.05 * weight) << f;
  }
  EXPECT_EQ(tg.labels.size(), readSto(dir + "/d/tau.sto").labels.size());
}

}  // namespace cmd_retarget_test
}  // namespace somato
