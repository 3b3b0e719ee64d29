// MuJoCo as an independent oracle for wrapping (core/paths/wrapping.h): a hinge "elbow"
// (about Z at the origin) with spatial tendons from a world site to a site on the forearm
// over a sphere and a cylinder geom at the joint (MuJoCo's <spatial> with <geom>, one with a
// sidesite), against the same wires over WrapSurfaces in somato. Over a sweep of the elbow
// angle: lengths and moment arms (-dl/dangle: MuJoCo's ten_J, somato's J) agree to rounding
// where both wrap or both run straight. Both solve the same problem in closed form (the
// great circle in the plane of centre, P and Q; the unrolled cylinder's straight line); a
// sidesite and a quadrant pick the side the same way where both wrap, but decide differently
// in some poses whether to wrap at all (MuJoCo's sidesite rule is not OpenSim's quadrant
// rule): those poses are counted, not compared (docs/wrapping.md).
#include <somato/plugin/kinematics/kinematics.h>

#include <mujoco/mujoco.h>

#include <Eigen/Geometry>

#include <fstream>
#include <memory>

#include "test_support.h"

namespace somato {
namespace mujoco_wrapping_test {

const char* kMjcf = R"(<mujoco model="wrap">
  <compiler angle="radian"/>
  <worldbody>
    <geom name="ball" type="sphere" size="0.04" pos="0 0 0" contype="0" conaffinity="0"/>
    <geom name="drum" type="cylinder" size="0.03 0.2" pos="0 0 0" contype="0" conaffinity="0"/>
    <site name="origin" pos="0.02 0.25 0.01"/>
    <site name="front" pos="0.2 0 0"/>
    <body name="forearm" pos="0 0 0">
      <joint name="elbow" type="hinge" axis="0 0 1" pos="0 0 0"/>
      <inertial pos="0 -0.1 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <site name="insertion" pos="0.03 -0.25 0.02"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="over_ball"><site site="origin"/><geom geom="ball"/><site site="insertion"/></spatial>
    <spatial name="over_drum"><site site="origin"/><geom geom="drum"/><site site="insertion"/></spatial>
    <spatial name="over_ball_front"><site site="origin"/><geom geom="ball" sidesite="front"/><site site="insertion"/></spatial>
  </tendon>
</mujoco>
)";

Model elbow() {
  Model m;
  m.name = "wrap_elbow";
  Body b;
  b.name = "forearm";
  b.mass_kg = 1;
  b.com_B_m = Vec3(0, -0.1, 0);
  m.bodies.push_back(b);
  Joint j;
  j.name = "elbow";
  j.type = JointType::Pin;
  j.parent = "ground";
  j.child = "forearm";
  m.joints.push_back(j);
  WrapSurface ball;
  ball.name = "ball";
  ball.body = "ground";
  ball.shape = WrapSurface::Shape::Sphere;
  ball.dimensions_m = Vec3(0.04, 0, 0);
  WrapSurface front = ball;
  front.name = "ball_front";
  front.quadrant = "+x";
  WrapSurface drum = ball;
  drum.name = "drum";
  drum.shape = WrapSurface::Shape::Cylinder;
  drum.dimensions_m = Vec3(0.03, 0.4, 0);
  m.wrap_surfaces = {ball, drum, front};
  for (const char* s : {"ball", "drum", "ball_front"}) {
    Wire w;
    w.name = std::string("over_") + s;
    w.points = {{"ground", Vec3(0.02, 0.25, 0.01)}, {"forearm", Vec3(0.03, -0.25, 0.02)}};
    w.wraps.push_back({s, -1, -1});
    m.wires.push_back(w);
  }
  return m;
}

struct MjDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
  void operator()(mjData* d) const { mj_deleteData(d); }
};

TEST(MujocoWrapping, SphereAndCylinderLengthsAndMomentArms) {
  const std::string path = test::tempDir("mujoco_wrapping") + "/wrap.xml";
  std::ofstream(path) << kMjcf;
  char error[1000] = "";
  std::unique_ptr<mjModel, MjDeleter> m(mj_loadXML(path.c_str(), nullptr, error, sizeof error));
  ASSERT_TRUE(m) << error;
  m->opt.jacobian = mjJAC_DENSE;
  std::unique_ptr<mjData, MjDeleter> d(mj_makeData(m.get()));
  SomatoSystem sys(elbow());
  StateWireKinematics kin(sys);
  const Vec3 origin(0.02, 0.25, 0.01);
  double worst_l = 0, worst_arm = 0;
  int compared = 0, wrapped = 0, mujoco_only = 0, somato_only = 0;
  for (double angle = -1.5; angle <= 0.6 + 1e-9; angle += 0.05) {
    d->qpos[0] = angle;
    mj_fwdPosition(m.get(), d.get());
    SimTK::State s = sys.makeDefaultState();
    sys.setCoordinates(s, Eigen::VectorXd::Constant(1, angle));
    sys.system().realize(s, SimTK::Stage::Position);
    kin.compute(s, false);
    const WireKinematicsData& k = kin.data();
    const Vec3 insertion =
        Eigen::AngleAxisd(angle, Vec3::UnitZ()).toRotationMatrix() * Vec3(0.03, -0.25, 0.02);
    for (int i = 0; i < 3; ++i) {
      const double l_mj = d->ten_length[i], arm_mj = -d->ten_J[i * m->nv];
      const bool mj_wraps = l_mj > (insertion - origin).norm() + 1e-12;
      const bool wraps = k.point_count[i] == 4;
      if (wraps) ++wrapped;
      if (mj_wraps != wraps) {
        // Only where a sidesite and a quadrant decide differently whether to wrap.
        EXPECT_EQ(i, 2) << "angle " << angle;
        ++(mj_wraps ? mujoco_only : somato_only);
        continue;
      }
      ++compared;
      worst_l = std::max(worst_l, std::abs(l_mj - k.length_m[i]));
      worst_arm = std::max(worst_arm, std::abs(arm_mj + k.J.coeff(i, 0)));
      EXPECT_NEAR(l_mj, k.length_m[i], 1e-9) << kin.paths().names()[i] << " angle " << angle;
      EXPECT_NEAR(arm_mj, -k.J.coeff(i, 0), 1e-8) << kin.paths().names()[i] << " angle " << angle;
    }
  }
  EXPECT_GT(compared, 100);
  EXPECT_GT(wrapped, 25);
  std::printf("MuJoCo wrapping: %d comparisons (%d wrapped in somato), max |dl| = %.3g m, "
              "max |d moment arm| = %.3g m; sidesite vs quadrant: %d poses only MuJoCo wraps, "
              "%d only somato\n",
              compared, wrapped, worst_l, worst_arm, mujoco_only, somato_only);
}

}  // namespace mujoco_wrapping_test
}  // namespace somato
