// Tests of plugin/src/system/system.cpp: the Simbody system built from a model, the generalized
// coordinate order and the meaning of every generalized speed.
#include <somato/plugin/system/system.h>

#include <somato/core/model/model_xml.h>

#include "random_model.h"
#include "test_support.h"

#include <Eigen/Geometry>
#include <random>

namespace somato {
namespace system_test {

Vec3 toEigen(const SimTK::Vec3& v) { return Vec3(v[0], v[1], v[2]); }

/// One body on a joint of the given type below a parent fixed to ground by a weld.
Model twoBodyModel(JointType type) {
  std::mt19937 rng(7);
  Model m;
  m.name = "two";
  for (int i = 0; i < 2; ++i) {
    Body b;
    b.name = i == 0 ? "parent" : "child";
    b.mass_kg = 2.0 + i;
    b.com_B_m = Vec3(0.01, -0.1, 0.02);
    b.inertia_com_B_kgm2 = Vec3(0.02, 0.01, 0.015).asDiagonal();
    m.bodies.push_back(b);
  }
  Joint w;
  w.name = "fix";
  w.type = JointType::Free;  // moved by u but we keep it at a tilted pose
  w.parent = "ground";
  w.child = "parent";
  w.parent_frame.position_m = Vec3(0.1, 1.0, 0.2);
  w.default_rotation_rad = Vec3(0.3, -0.2, 0.5);
  m.joints.push_back(w);
  Joint j;
  j.name = "j";
  j.type = type;
  j.parent = "parent";
  j.child = "child";
  j.parent_frame = {Vec3(0.05, -0.3, 0.01), test::randomRotationVector(rng, 1.0)};
  j.child_frame = {Vec3(0.0, 0.15, 0.02), test::randomRotationVector(rng, 1.0)};
  if (type == JointType::Pin) {
    j.axis = Vec3(1, 2, 0.5).normalized();
    j.default_angle_rad = 0.7;
  }
  if (type == JointType::Free || type == JointType::Ball)
    j.default_rotation_rad = Vec3(0.2, 0.4, -0.6);
  if (type == JointType::Free) j.default_position_m = Vec3(0.01, 0.02, 0.03);
  m.joints.push_back(j);
  return m;
}

TEST(System, DofNamesOrderAndSimbodyIndicesAgree) {
  SomatoSystem sys(test::makeRandomModel({}, 3));
  const Topology& topo = sys.topology();
  SimTK::State s = sys.makeDefaultState();
  EXPECT_EQ(s.getNU(), topo.ndof);
  int expected = 0;
  for (size_t k = 0; k < topo.links.size(); ++k) {
    const Link& L = topo.links[k];
    EXPECT_EQ(L.dof_offset, expected);
    expected += L.dof_count;
    if (L.dof_count) {
      EXPECT_EQ(int(sys.mobilizedBody(int(k)).getFirstUIndex(s)), L.dof_offset);
    }
    if (L.parent >= 0) {
      EXPECT_LT(L.parent, int(k));  // parent before child
    }
  }
  EXPECT_EQ(expected, topo.ndof);
  // Names: <joint>.wx ... for ball/free, .vx.. for free, .angle for pins.
  for (const Link& L : topo.links) {
    if (L.type == JointType::Free) {
      EXPECT_EQ(topo.dof_names[L.dof_offset], L.joint_name + ".wx");
      EXPECT_EQ(topo.dof_names[L.dof_offset + 5], L.joint_name + ".vz");
      EXPECT_EQ(topo.coordinate_names[L.coord_offset + 3], L.joint_name + ".px");
    }
    if (L.type == JointType::Ball) {
      EXPECT_EQ(topo.dof_names[L.dof_offset + 2], L.joint_name + ".wz");
    }
    if (L.type == JointType::Pin) {
      EXPECT_EQ(topo.dof_names[L.dof_offset], L.joint_name + ".angle");
    }
  }
}

TEST(System, MassPropertiesAndGravity) {
  const Model m = test::makeRandomModel({}, 5);
  SomatoSystem sys(m);
  SimTK::State s = sys.makeDefaultState();
  double total = 0;
  for (const Body& b : m.bodies) total += b.mass_kg;
  EXPECT_NEAR(sys.matter().calcSystemMass(s), total, 1e-12);
  // COM of a body in ground equals X_GB * com.
  for (size_t k = 0; k < sys.topology().links.size(); ++k) {
    const Link& L = sys.topology().links[k];
    if (L.is_virtual) continue;
    const SimTK::MobilizedBody& mb = sys.mobilizedBody(int(k));
    const Vec3 com = toEigen(mb.getBodyMassCenterStation(s));
    EXPECT_LE((com - m.bodies[L.element].com_B_m).norm(), 1e-14);
    EXPECT_NEAR(mb.getBodyMass(s), m.bodies[L.element].mass_kg, 1e-14);
  }
}

TEST(System, CoordinatesRoundTrip) {
  SomatoSystem sys(test::makeRandomModel({}, 9));
  std::mt19937 rng(1);
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd c = defaultCoordinates(sys.model(), sys.topology());
  for (const Link& L : sys.topology().links) {
    if (L.type == JointType::Ball || L.type == JointType::Free)
      c.segment<3>(L.coord_offset) = test::randomRotationVector(rng, 3.0);
    if (L.type == JointType::Pin) c[L.coord_offset] = 1.234;
  }
  sys.setCoordinates(s, c);
  sys.system().realize(s, SimTK::Stage::Position);
  EXPECT_LE((sys.getCoordinates(s) - c).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(sys.setCoordinates(s, Eigen::VectorXd::Zero(1)), std::invalid_argument);
  EXPECT_THROW(sys.setSpeeds(s, Eigen::VectorXd::Zero(1)), std::invalid_argument);
}

// The pose X_GC of the child follows X_GP * X_PF * X_FM(q) * inverse(X_CM).
TEST(System, JointPoseComposition) {
  for (JointType type : {JointType::Free, JointType::Ball, JointType::Pin, JointType::Weld}) {
    const Model m = twoBodyModel(type);
    SomatoSystem sys(m);
    SimTK::State s = sys.makeDefaultState();
    const Joint& j = m.joints[1];
    Eigen::Isometry3d X_PF = Eigen::Isometry3d::Identity(), X_CM = X_PF, X_FM = X_PF;
    X_PF.linear() = rotationFromVector(j.parent_frame.rotation_rad);
    X_PF.translation() = j.parent_frame.position_m;
    X_CM.linear() = rotationFromVector(j.child_frame.rotation_rad);
    X_CM.translation() = j.child_frame.position_m;
    if (type == JointType::Free || type == JointType::Ball)
      X_FM.linear() = rotationFromVector(j.default_rotation_rad);
    if (type == JointType::Free) X_FM.translation() = j.default_position_m;
    if (type == JointType::Pin)
      X_FM.linear() = Eigen::AngleAxisd(j.default_angle_rad, j.axis).toRotationMatrix();
    const SimTK::Transform& P = sys.mobilizedBody(0).getBodyTransform(s);
    const SimTK::Transform& C = sys.mobilizedBody(1).getBodyTransform(s);
    Eigen::Isometry3d X_GP = Eigen::Isometry3d::Identity();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) X_GP.linear()(a, b) = P.R()[a][b];
    X_GP.translation() = toEigen(P.p());
    const Eigen::Isometry3d X_GC = X_GP * X_PF * X_FM * X_CM.inverse();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        EXPECT_NEAR(X_GC.linear()(a, b), C.R()[a][b], 1e-13) << toString(type);
    EXPECT_LE((X_GC.translation() - toEigen(C.p())).norm(), 1e-13) << toString(type);
  }
}

// Ball and free u[0..2] = angular velocity of M relative to F expressed in F; free u[3..5] =
// velocity of M's origin relative to F expressed in F; pin u = rate about the axis.
TEST(System, MeaningOfGeneralizedSpeeds) {
  for (JointType type : {JointType::Free, JointType::Ball, JointType::Pin}) {
    const Model m = twoBodyModel(type);
    SomatoSystem sys(m);
    SimTK::State s = sys.makeDefaultState();
    Eigen::VectorXd u = Eigen::VectorXd::Zero(sys.ndof());
    const Vec3 w_F(0.3, -1.1, 0.7), v_F(0.2, 0.5, -0.4);
    const int o = sys.topology().links[1].dof_offset;
    if (type == JointType::Pin)
      u[o] = 0.9;
    else
      u.segment<3>(o) = w_F;
    if (type == JointType::Free) u.segment<3>(o + 3) = v_F;
    sys.setSpeeds(s, u);
    sys.system().realize(s, SimTK::Stage::Velocity);
    const SimTK::MobilizedBody& parent = sys.mobilizedBody(0);
    const SimTK::MobilizedBody& child = sys.mobilizedBody(1);
    // R_GF from the model's joint frame F (not Simbody's, which is turned for pins).
    const SimTK::Rotation& R_GP = parent.getBodyRotation(s);
    Mat3 R;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) R(a, b) = R_GP[a][b];
    R = R * rotationFromVector(m.joints[1].parent_frame.rotation_rad);
    const Vec3 w_G = toEigen(child.getBodyAngularVelocity(s));
    const Vec3 expected_w =
        type == JointType::Pin ? Vec3(R * m.joints[1].axis.normalized() * 0.9) : Vec3(R * w_F);
    EXPECT_LE((w_G - expected_w).norm(), 1e-13) << toString(type);
    // Velocity of M's origin (in ground) = R_GF v_F (F is at rest: parent has u = 0).
    const SimTK::Vec3 p_BM = child.getOutboardFrame(s).p();
    const Vec3 v_M = toEigen(child.findStationVelocityInGround(s, p_BM));
    const Vec3 expected_v = type == JointType::Free ? Vec3(R * v_F) : Vec3::Zero();
    EXPECT_LE((v_M - expected_v).norm(), 1e-13) << toString(type);
  }
}

TEST(System, RejectsAnInconsistentModel) {
  Model m = twoBodyModel(JointType::Ball);
  m.joints[1].parent = "nowhere";
  try {
    SomatoSystem sys(m);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nowhere"), std::string::npos) << e.what();
  }
}

TEST(System, MasslessVirtualLinksOrRegularisingMass) {
  Model m = test::makeRandomModel({}, 4);
  SomatoSystem massless(m);
  SystemOptions opt;
  opt.virtual_link_mass_kg = 1e-3;
  SomatoSystem regular(m, opt);
  SimTK::State a = massless.makeDefaultState(), b = regular.makeDefaultState();
  double total = 0;
  for (const Body& body : m.bodies) total += body.mass_kg;
  EXPECT_NEAR(massless.matter().calcSystemMass(a), total, 1e-12);
  EXPECT_NEAR(regular.matter().calcSystemMass(b), total + 1e-3 * m.virtual_links.size(), 1e-12);
}

}  // namespace system_test
}  // namespace somato
