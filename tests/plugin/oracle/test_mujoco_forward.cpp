// MuJoCo as an independent oracle for forward dynamics: a pendulum held by a spatial tendon
// (spring + damper) built in MJCF here and in somato from the same initial state; the joint
// angle trajectories must agree to 1e-4 rad over 1 s. MuJoCo: RK4, 1e-4 s steps; somato: its
// default Dormand-Prince at accuracy 1e-10, the linear law (no toe region). The tendon stays
// taut throughout (asserted), where MuJoCo's linear tendon spring -k (l - l0) - c ldot equals
// somato's ligament law.
#include <somato/plugin/simulation/simulation.h>

#include <mujoco/mujoco.h>

#include <cmath>
#include <fstream>

#include "test_support.h"

namespace somato {
namespace mujoco_forward_test {

const double kStiffness = 200, kDamping = 2, kSlack = 0.3, kAngle0 = 0.5;

const char* kMjcf = R"(<mujoco model="tendon_pendulum">
  <option timestep="1e-4" integrator="RK4" gravity="0 -9.80665 0"/>
  <worldbody>
    <site name="anchor" pos="0.3 0 0"/>
    <body name="bob" pos="0 0 0">
      <joint name="pin" type="hinge" axis="0 0 1" pos="0 0 0"/>
      <inertial pos="0.05 -0.5 0" mass="1.3" fullinertia="0.012 0.008 0.011 0.001 0 0"/>
      <site name="insertion" pos="0.02 -0.45 0.01"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="lig" stiffness="200" damping="2" springlength="0.3">
      <site site="anchor"/>
      <site site="insertion"/>
    </spatial>
  </tendon>
</mujoco>)";

Model somatoPendulum() {
  Model m;
  m.name = "tendon_pendulum";
  Body b;
  b.name = "bob";
  b.mass_kg = 1.3;
  b.com_B_m = Vec3(0.05, -0.5, 0);
  b.inertia_com_B_kgm2 << 0.012, 0.001, 0, 0.001, 0.008, 0, 0, 0, 0.011;
  m.bodies = {b};
  Joint j;
  j.name = "pin";
  j.type = JointType::Pin;
  j.parent = "ground";
  j.child = "bob";
  j.axis = Vec3::UnitZ();
  m.joints = {j};
  Wire w;
  w.name = "lig";
  w.kind = WireKind::Ligament;
  w.points = {{"ground", Vec3(0.3, 0, 0)}, {"bob", Vec3(0.02, -0.45, 0.01)}};
  w.slack_length_m = kSlack;
  w.stiffness_N_per_m = kStiffness;
  w.damping_Ns_per_m = kDamping;
  m.wires = {w};
  return m;
}

TEST(MujocoForward, TendonPendulumAgrees) {
  const std::string dir = test::tempDir("mujoco_forward");
  const std::string path = dir + "/pendulum.xml";
  std::ofstream(path) << kMjcf;
  char err[1000] = "";
  mjModel* mm = mj_loadXML(path.c_str(), nullptr, err, sizeof err);
  ASSERT_NE(mm, nullptr) << err;
  mjData* md = mj_makeData(mm);
  md->qpos[0] = kAngle0;
  mj_forward(mm, md);

  SimulationOptions opt;
  opt.accuracy = 1e-10;
  opt.report_interval_s = 0.01;
  opt.forces.toe_stretch_m = 0;  // MuJoCo's tendon spring is linear
  Simulation sim(somatoPendulum(), opt);
  Eigen::VectorXd c(1);
  c[0] = kAngle0;
  sim.system().setCoordinates(sim.updState(), c);
  SimulationRecord rec;
  const SimulationReport st = sim.run(1.0, rec);
  ASSERT_TRUE(st.status.ok()) << st.status.message;
  ASSERT_EQ(rec.time_s.size(), 101u);

  double worst = 0, min_tension = 1e300, range = 0;
  for (size_t k = 0; k < rec.time_s.size(); ++k) {
    if (k > 0)
      for (int i = 0; i < 100; ++i) mj_step(mm, md);
    EXPECT_NEAR(md->time, rec.time_s[k], 1e-9);
    worst = std::max(worst, std::abs(md->qpos[0] - rec.coordinates[k][0]));
    range = std::max(range, std::abs(rec.coordinates[k][0] - kAngle0));
    min_tension = std::min(min_tension, rec.tensions_N[k][0]);
    // Same tendon length as MuJoCo's.
    EXPECT_NEAR(md->ten_length[0], rec.lengths_m[k][0], 1e-4);
  }
  std::printf(
      "max |angle_mujoco - angle_somato| = %.3g rad over 1 s (motion range %.3g rad, "
      "min tension %.3g N)\n",
      worst, range, min_tension);
  EXPECT_GT(range, 0.1);        // it swings
  EXPECT_GT(min_tension, 0.5);  // taut throughout: the laws coincide
  EXPECT_LE(worst, 1e-4);
  mj_deleteData(md);
  mj_deleteModel(mm);
}

}  // namespace mujoco_forward_test
}  // namespace somato
