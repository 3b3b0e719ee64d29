// Tests of core/src/paths/wire_kinematics.cpp on hand-made pose geometry with closed-form answers
// (the Simbody-fed, randomised finite-difference and virtual-work tests are in
// tests/plugin/kinematics/test_kinematics.cpp).
#include <somato/core/paths/wire_kinematics.h>

#include "test_support.h"

#include <Eigen/Geometry>

namespace somato {
namespace {

// Ground -> pin "elbow" about Z at the origin -> body "forearm"; a free "float" body.
Model elbow() {
  Model m;
  for (const char* n : {"forearm", "float"}) {
    Body b;
    b.name = n;
    b.mass_kg = 1;
    m.bodies.push_back(b);
  }
  Joint pin;
  pin.name = "elbow";
  pin.type = JointType::Pin;
  pin.parent = "ground";
  pin.child = "forearm";
  m.joints.push_back(pin);
  Joint fr;
  fr.name = "float";
  fr.type = JointType::Free;
  fr.parent = "ground";
  fr.child = "float";
  m.joints.push_back(fr);
  Wire w;  // flexor: from ground (humerus) over the elbow to the forearm
  w.name = "flexor";
  w.points = {{"ground", Vec3(0.02, 0.25, 0)}, {"forearm", Vec3(0.03, -0.04, 0)}};
  m.wires.push_back(w);
  Wire v;  // with a via-point on ground and one on the forearm
  v.name = "via";
  v.points = {{"ground", Vec3(-0.02, 0.2, 0.01)},
              {"ground", Vec3(-0.03, 0.02, 0)},
              {"forearm", Vec3(-0.02, -0.03, 0.0)},
              {"forearm", Vec3(-0.01, -0.2, 0.01)}};
  m.wires.push_back(v);
  Cartilage c;
  c.name = "pad";
  c.a = {"float", Vec3(0.1, 0, 0)};
  c.b = {"ground", Vec3(0, 0, 0)};
  m.cartilages.push_back(c);
  return m;
}

struct ElbowScene {
  Model model = elbow();
  Topology topo = buildTopology(model);
  WirePaths paths{model, topo};
  PoseGeometry pose;
  // Elbow angle theta; float body at p with orientation Rf.
  void set(double theta, const Vec3& p, const Mat3& Rf) {
    pose.resize(topo);
    pose.R_GL[0] = Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix();
    pose.p_GL_m[0].setZero();
    pose.dof_axis_G[0] = Vec3::UnitZ();
    pose.joint_origin_G_m[0].setZero();
    pose.R_GL[1] = Rf;
    pose.p_GL_m[1] = p;
    pose.joint_origin_G_m[1] = p;
    for (int a = 0; a < 3; ++a) {
      pose.dof_axis_G[1 + a] = Vec3::Unit(a);  // F = ground frame
      pose.dof_axis_G[4 + a] = Vec3::Unit(a);
    }
  }
};

TEST(WireKinematics, ClosedFormPinWire) {
  ElbowScene s;
  WireKinematicsData data(s.paths);
  for (double theta : {0.0, 0.4, 1.2, 2.0}) {
    s.set(theta, Vec3(0.3, 0.1, -0.2), Mat3::Identity());
    computeWireKinematics(s.paths, s.pose, data);
    const Mat3 R = Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix();
    const Vec3 A(0.02, 0.25, 0), B = R * Vec3(0.03, -0.04, 0);
    const double l = (B - A).norm();
    EXPECT_NEAR(data.length_m[0], l, 1e-15);
    const double dl = (B - A).dot(Vec3::UnitZ().cross(B)) / l;
    EXPECT_NEAR(data.J.coeff(0, 0), dl, 1e-15);
    // The flexor touches only the elbow DOF.
    EXPECT_EQ(s.paths.dofsOf(0), std::vector<int>{0});
    // Via-point wire: two segments on ground and forearm don't move; one spans the elbow.
    const Vec3 P1(-0.03, 0.02, 0), P2 = R * Vec3(-0.02, -0.03, 0.0);
    const Vec3 P0(-0.02, 0.2, 0.01), P3 = R * Vec3(-0.01, -0.2, 0.01);
    EXPECT_NEAR(data.length_m[1], (P1 - P0).norm() + (P2 - P1).norm() + (P3 - P2).norm(), 1e-15);
    EXPECT_NEAR(data.J.coeff(1, 0), (P2 - P1).normalized().dot(Vec3::UnitZ().cross(P2)), 1e-15);
  }
}

TEST(WireKinematics, FreeJointRotationAndTranslationColumns) {
  ElbowScene s;
  WireKinematicsData data(s.paths);
  const Mat3 Rf = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Vec3 p(0.3, 0.1, -0.2);
  s.set(0.5, p, Rf);
  computeWireKinematics(s.paths, s.pose, data);
  const Vec3 a = p + Rf * Vec3(0.1, 0, 0);  // cartilage point on the float body
  const Vec3 u = (Vec3::Zero() - a).normalized();  // segment direction a -> ground origin
  EXPECT_NEAR(data.length_m[2], a.norm(), 1e-15);
  // Only the float body's six DOFs: l = |0 - a|, dl = -u . da.
  EXPECT_EQ(s.paths.dofsOf(2), (std::vector<int>{1, 2, 3, 4, 5, 6}));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(data.J.coeff(2, 1 + k), -u.dot(Vec3::Unit(k).cross(a - p)), 1e-15);
    EXPECT_NEAR(data.J.coeff(2, 4 + k), -u.dot(Vec3::Unit(k)), 1e-15);
  }
  // l̇ = J u.
  Eigen::VectorXd qd(7);
  qd << 0.3, 0.1, -0.2, 0.5, 1.0, 2.0, -1.0;
  computeLengtheningSpeeds(qd, data);
  EXPECT_NEAR(data.lengthening_speed_m_per_s[2], (data.J * qd)[2], 1e-15);
  Eigen::VectorXd lengths(3);
  computeWireLengths(s.paths, s.pose, lengths);
  EXPECT_EQ(lengths, data.length_m);
}

TEST(WireKinematics, CoincidentPointsGiveFiniteJacobian) {
  ElbowScene s;
  s.model.wires[0].points[0].position_m = Vec3::Zero();
  s.model.wires[0].points[1].position_m = Vec3::Zero();  // both at the elbow centre
  WirePaths paths(s.model, s.topo);
  WireKinematicsData data(paths);
  s.set(0.3, Vec3::Zero(), Mat3::Identity());
  computeWireKinematics(paths, s.pose, data);
  EXPECT_EQ(data.length_m[0], 0.0);
  EXPECT_TRUE(Eigen::MatrixXd(data.J).allFinite());
}

TEST(WireKinematics, RowsAreWiresThenCartilagesAndUnknownBodyThrows) {
  ElbowScene s;
  EXPECT_EQ(s.paths.names(), (std::vector<std::string>{"flexor", "via", "pad"}));
  EXPECT_EQ(s.paths.jacobianPattern().rows(), 3);
  EXPECT_EQ(s.paths.jacobianPattern().cols(), 7);
  Model bad = s.model;
  bad.wires[0].points[1].body = "humerous";
  EXPECT_THROW(WirePaths(bad, s.topo), std::invalid_argument);
}

}  // namespace
}  // namespace somato
