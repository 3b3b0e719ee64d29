// Tests of `somato inverse-dynamics --lab-up/--lab-forward` (tools/analysis_args.cpp,
// plugin/src/analysis/analysis.cpp): the C3D force plates of gait-pig.c3d rotated into the
// model frame by the lab axes in the language of `somato ik`, given or detected from the C3D's
// markers against human53's; both equal the z-up default exactly for this z-up lab.
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/model/topology.h>

#include <gtest/gtest.h>

#include "test_support.h"

namespace somato {
namespace cmd_id_lab_axes_test {

TEST(CmdIdLabAxes, GivenAndDetectedAxesEqualTheZUpDefault) {
  SOMATO_REQUIRE_SHARED_DATA(shared);
  const std::string dir = test::tempDir("id_lab");
  const std::string human = test::modelPath("human53.xml");
  // human53 standing still over most of the trial (the plates' loads cover 0..2.84 s).
  const Model model = loadModel(human);
  const Topology topo = buildTopology(model);
  const int n = 20;
  Eigen::VectorXd time(n);
  Eigen::MatrixXd q(n, topo.ncoord);
  for (int f = 0; f < n; ++f) {
    time[f] = 0.14 * f;  // to 2.66 s, inside the plates' 2.84 s
    q.row(f) = defaultCoordinates(model, topo).transpose();
  }
  writeSto(makeTable("standing", topo.coordinate_names, time, q), dir + "/q.sto");
  const std::string base = test::somatoBinary() + " inverse-dynamics --model " + human +
                           " --motion " + dir + "/q.sto --cutoff 0 --c3d " + shared +
                           "/c3d/c3d_org_misc/gait-pig.c3d --platform 1=foot_l,2=foot_r ";
  std::string out;
  ASSERT_EQ(test::run(base + "--out " + dir + "/default", &out), 0) << out;
  ASSERT_EQ(test::run(base + "--lab-up auto --out " + dir + "/auto", &out), 0) << out;
  EXPECT_NE(out.find("somato: lab frame: up = +z, forward = +x (detected from"), std::string::npos)
      << out;
  ASSERT_EQ(test::run(base + "--lab-up z --lab-forward +x --out " + dir + "/given", &out), 0)
      << out;
  EXPECT_EQ(out.find("lab frame:"), std::string::npos) << out;  // nothing detected
  const std::string loads = test::readFile(dir + "/default/loads.sto");
  EXPECT_GT(readSto(dir + "/default/loads.sto").data.cwiseAbs().maxCoeff(), 100);  // N: loaded
  EXPECT_EQ(test::readFile(dir + "/auto/loads.sto"), loads);
  EXPECT_EQ(test::readFile(dir + "/given/loads.sto"), loads);
  // Another lab: up = -y, forward = +x turns the plates' vertical force into the model's -Z.
  ASSERT_EQ(test::run(base + "--lab-up -y --lab-forward x --out " + dir + "/other", &out), 0)
      << out;
  EXPECT_NE(test::readFile(dir + "/other/loads.sto"), loads);

  // Bad combinations.
  EXPECT_EQ(test::run(base + "--lab-frame z-up --lab-up z --out " + dir + "/b", &out), 2);
  EXPECT_NE(out.find("give --lab-frame or --lab-up/--lab-forward, not both"), std::string::npos)
      << out;
  EXPECT_EQ(test::run(base + "--lab-forward x --out " + dir + "/b", &out), 2);
  EXPECT_NE(out.find("--lab-forward needs --lab-up"), std::string::npos) << out;
  EXPECT_EQ(test::run(base + "--lab-up q --out " + dir + "/b", &out), 2);
  EXPECT_EQ(test::run(test::somatoBinary() + " inverse-dynamics --model " + human + " --motion " +
                          dir + "/q.sto --lab-up z --lab-forward x --out " + dir + "/b",
                      &out),
            2);
  EXPECT_NE(out.find("--lab-up/--lab-forward need --c3d"), std::string::npos) << out;
}

}  // namespace cmd_id_lab_axes_test
}  // namespace somato
