// Tests of tools/cmd_inverse_dynamics.cpp: run `somato inverse-dynamics` on arm_biceps with a
// synthetic motion; check its files against the in-process computation and bad inputs.
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <fstream>

namespace somato {
namespace cmd_inverse_dynamics_test {

std::string bin() { return test::somatoBinary(); }
std::string arm() { return test::modelPath("arm_biceps.xml"); }

TEST(CmdInverseDynamics, ArmMotionMatchesInProcessAndSynthSpeeds) {
  const std::string dir = test::tempDir("cmd_id_arm");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + arm() + " --out " + dir +
                          "/q.sto --speeds-out " + dir + "/u.sto --duration 1 --rate 400",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(bin() + " inverse-dynamics --model " + arm() + " --motion " + dir +
                          "/q.sto --cutoff 0 --out " + dir + "/id",
                      &out),
            0)
      << out;
  SomatoSystem sys(loadModel(arm()));
  const Topology& topo = sys.topology();
  const Table tau = readSto(dir + "/id/tau.sto"), q = readSto(dir + "/id/motion.sto"),
              u = readSto(dir + "/id/speeds.sto"), a = readSto(dir + "/id/accelerations.sto"),
              us = readSto(dir + "/u.sto"), vl = readSto(dir + "/id/virtual_links.sto");
  ASSERT_EQ(tau.rows(), 401);
  ASSERT_EQ(static_cast<int>(tau.labels.size()), topo.ndof);
  const Eigen::MatrixXd synth_u = speedsFromTable(us, topo, "u.sto");
  // Skeletal speeds from differentiating the poses match the synthetic motion's speeds.
  double worst = 0, scale = 0;
  for (int f = 2; f < 399; ++f)
    for (int d = 0; d < topo.ndof; ++d)
      if (!topo.links[topo.dof_link[d]].is_virtual) {
        worst = std::max(worst, std::abs(u.data(f, d) - synth_u(f, d)));
        scale = std::max(scale, std::abs(synth_u(f, d)));
      }
  EXPECT_LT(worst, 1e-6 * scale) << "scale " << scale;
  // tau of a frame equals the in-process inverse dynamics on the written motion.
  InverseDynamics id(sys);
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd t;
  for (int f : {0, 123, 400}) {
    sys.setCoordinates(s, q.data.row(f).transpose());
    sys.setSpeeds(s, u.data.row(f).transpose());
    sys.system().realize(s, SimTK::Stage::Velocity);
    id.compute(s, a.data.row(f).transpose(), {}, t);
    EXPECT_LT((t - tau.data.row(f).transpose()).lpNorm<Eigen::Infinity>(), 1e-12 * (1 + t.norm()))
        << f;
    EXPECT_GT(t.norm(), 0.1);
  }
  // Virtual-link rows are zero; links converged every frame.
  for (int d = 0; d < topo.ndof; ++d)
    if (topo.links[topo.dof_link[d]].is_virtual) {
      EXPECT_EQ(tau.data.col(d).cwiseAbs().maxCoeff(), 0.0);
    }
  const int conv = vl.findColumn("pose_converged");
  ASSERT_GE(conv, 0);
  EXPECT_EQ(vl.data.col(conv).minCoeff(), 1.0);
  EXPECT_LT(vl.data.col(vl.findColumn("pose_residual")).maxCoeff(), 1e-6);
}

TEST(CmdInverseDynamics, ExternalLoadChangesTauByJacobianTranspose) {
  const std::string dir = test::tempDir("cmd_id_loads");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + arm() + " --out " + dir +
                          "/q.sto --duration 0.5 --rate 100",
                      &out),
            0)
      << out;
  {
    std::ofstream f(dir + "/loads.sto");
    f << "loads\nendheader\ntime\tradius.fx\tradius.fy\tradius.fz\tradius.px\tradius.py\tradius."
         "pz\n"
      << "0\t0\t-20\t0\t0.2\t1.0\t0.25\n1\t0\t-20\t0\t0.2\t1.0\t0.25\n";
  }
  ASSERT_EQ(test::run(bin() + " inverse-dynamics --model " + arm() + " --motion " + dir +
                          "/q.sto --out " + dir + "/a",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(bin() + " inverse-dynamics --model " + arm() + " --motion " + dir +
                          "/q.sto --loads " + dir + "/loads.sto --out " + dir + "/b",
                      &out),
            0)
      << out;
  const Table ta = readSto(dir + "/a/tau.sto"), tb = readSto(dir + "/b/tau.sto"),
              q = readSto(dir + "/a/motion.sto");
  SomatoSystem sys(loadModel(arm()));
  SimTK::State s = sys.makeDefaultState();
  const int f = 20;
  sys.setCoordinates(s, q.data.row(f).transpose());
  sys.system().realize(s, SimTK::Stage::Position);
  const SimTK::MobilizedBody& mb = sys.mobilizedBody(sys.topology().findLink("radius"));
  SimTK::Matrix JS;
  sys.matter().calcStationJacobian(s, mb.getMobilizedBodyIndex(),
                                   mb.findStationAtGroundPoint(s, SimTK::Vec3(0.2, 1.0, 0.25)), JS);
  for (int d = 0; d < sys.ndof(); ++d)
    EXPECT_NEAR(ta.data(f, d) - tb.data(f, d), JS(1, d) * -20.0, 1e-9)
        << sys.topology().dof_names[d];
}

TEST(CmdInverseDynamics, BadInputsGiveClearErrors) {
  const std::string dir = test::tempDir("cmd_id_bad");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + arm() + " --out " + dir +
                          "/q.sto --duration 0.5 --rate 100",
                      &out),
            0);
  EXPECT_NE(test::run(bin() + " inverse-dynamics --model " + arm() + " --motion " + dir +
                          "/missing.sto --out " + dir + "/x",
                      &out),
            0);
  EXPECT_NE(out.find("missing.sto"), std::string::npos) << out;
  EXPECT_NE(test::run(bin() + " inverse-dynamics --model " + arm() + " --motion " + dir +
                          "/q.sto --cutoff 80 --out " + dir + "/x",
                      &out),
            0);
  EXPECT_NE(out.find("q.sto"), std::string::npos) << out;
  EXPECT_NE(out.find("cut-off"), std::string::npos) << out;
  {
    std::ofstream f(dir + "/bad_loads.sto");
    f << "loads\nendheader\ntime\thumerus.fx\tnobody.fx\tnobody.fy\tnobody."
         "fz\n0\t1\t0\t0\t0\n1\t1\t0\t0\t0\n";
  }
  EXPECT_NE(test::run(bin() + " inverse-dynamics --model " + arm() + " --motion " + dir +
                          "/q.sto --loads " + dir + "/bad_loads.sto --out " + dir + "/x",
                      &out),
            0);
  EXPECT_NE(out.find("bad_loads.sto"), std::string::npos) << out;
  EXPECT_NE(out.find("nobody"), std::string::npos) << out;
  EXPECT_NE(out.find("humerus"), std::string::npos) << out;  // fy, fz missing
  EXPECT_EQ(test::run(bin() + " inverse-dynamics --model " + arm() + " --out " + dir + "/x", &out),
            2);
  EXPECT_NE(out.find("--motion"), std::string::npos) << out;
}

}  // namespace cmd_inverse_dynamics_test
}  // namespace somato
