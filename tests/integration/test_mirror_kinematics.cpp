// Mirroring through Simbody: a mirrored model at the mirrored pose has the same wire lengths and
// the mirrored Jacobian; mirrorSide adds an exact left side.
#include <somato/core/model/joint_limit.h>
#include <somato/core/model/mirror.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/kinematics.h>

#include "random_model.h"
#include "test_support.h"

#include <algorithm>
#include <random>

namespace somato {
namespace mirror_kinematics_test {

const Mat3 S = Vec3(1, 1, -1).asDiagonal();

Eigen::VectorXd mirrorCoordinates(const Topology& t, const Eigen::VectorXd& c) {
  Eigen::VectorXd m = c;
  for (int i = 0; i < t.ncoord; ++i) {
    const std::string& name = t.coordinate_names[i];
    const std::string comp = name.substr(name.rfind('.') + 1);
    if (comp == "rx" || comp == "ry" || comp == "pz") m[i] = -c[i];
  }
  return m;
}
double dofSign(const std::string& dof) {
  const std::string comp = dof.substr(dof.rfind('.') + 1);
  return (comp == "wx" || comp == "wy" || comp == "vz") ? -1.0 : 1.0;
}

TEST(Mirror, MirroredModelHasTheSameLengthsAtMirroredPosesAndTheMirroredJacobian) {
  std::mt19937 rng(11);
  for (unsigned seed : {4u, 5u, 6u}) {
    const Model m = test::makeRandomModel(test::RandomModelSpec{}, seed);
    const Model mm = mirrorModel(m);
    ASSERT_TRUE(validate(mm).empty());
    SomatoSystem a(m), b(mm);
    StateWireKinematics ka(a), kb(b);
    const Topology& t = a.topology();
    ASSERT_EQ(t.dof_names, b.topology().dof_names);
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::VectorXd c = defaultCoordinates(m, t);
      for (const Link& L : t.links) {
        if (L.type == JointType::Ball || L.type == JointType::Free)
          c.segment<3>(L.coord_offset) = test::randomRotationVector(rng, 2.0);
        if (L.type == JointType::Free) c.segment<3>(L.coord_offset + 3) += 0.05 * Vec3::Random();
        if (L.type == JointType::Pin) c[L.coord_offset] = 1.5 * Eigen::VectorXd::Random(1)[0];
      }
      SimTK::State sa = a.makeDefaultState(), sb = b.makeDefaultState();
      a.setCoordinates(sa, c);
      b.setCoordinates(sb, mirrorCoordinates(t, c));
      a.system().realize(sa, SimTK::Stage::Position);
      b.system().realize(sb, SimTK::Stage::Position);
      ka.compute(sa, false);
      kb.compute(sb, false);
      const Eigen::VectorXd& la = ka.data().length_m;
      const Eigen::VectorXd& lb = kb.data().length_m;
      ASSERT_EQ(la.size(), lb.size());
      EXPECT_LT((la - lb).cwiseAbs().maxCoeff(), 1e-12) << "seed " << seed;
      EXPECT_GT(la.minCoeff(), 0);
      const Eigen::MatrixXd Ja = Eigen::MatrixXd(ka.data().J);
      Eigen::MatrixXd Jb = Eigen::MatrixXd(kb.data().J);
      for (int d = 0; d < t.ndof; ++d) Jb.col(d) *= dofSign(t.dof_names[d]);
      EXPECT_LT((Ja - Jb).cwiseAbs().maxCoeff(), 1e-12) << "seed " << seed;
      EXPECT_GT(Ja.cwiseAbs().maxCoeff(), 1e-3);
    }
  }
}

// elbow_ligaments.xml with every name given the suffix _r, hung on a midline "trunk".
Model rightArm() {
  Model m = loadModel(test::modelPath("elbow_ligaments.xml"));
  auto r = [](std::string& s) {
    if (s != "ground") s += "_r";
  };
  for (Body& b : m.bodies) {
    r(b.name);
    for (auto& bone : b.bones) r(bone);
    b.region = "arm_r";
  }
  for (Joint& j : m.joints) {
    r(j.name);
    r(j.parent);
    r(j.child);
  }
  for (VirtualLink& v : m.virtual_links) {
    r(v.name);
    r(v.parent);
  }
  for (Wire& w : m.wires) {
    r(w.name);
    for (auto& p : w.points) r(p.body);
  }
  for (Marker& k : m.markers) r(k.body);
  Body trunk;
  trunk.name = "trunk";
  trunk.mass_kg = 30;
  trunk.com_B_m = Vec3(0, 0.2, 0);
  m.bodies.insert(m.bodies.begin(), trunk);
  Joint free;
  free.name = "trunk";
  free.type = JointType::Free;
  free.parent = "ground";
  free.child = "trunk";
  free.parent_frame.position_m = Vec3(0, 1.1, 0);
  m.joints.insert(m.joints.begin(), free);
  m.joints[1].parent = "trunk";  // shoulder_r
  m.joints[1].parent_frame.position_m = Vec3(0, 0.3, 0.18);
  m.joints[1].ranges.push_back({"rx", -0.5, 0.2});
  Wire w;  // a midline-to-side wire
  w.name = "pectoral_r";
  w.points = {{"trunk", Vec3(0.1, 0.25, 0.02)}, {"humerus_r", Vec3(0.02, -0.05, 0.01)}};
  m.wires.push_back(w);
  return m;
}

TEST(Mirror, MirrorSideAddsAnExactLeftSide) {
  const Model right = rightArm();
  ASSERT_TRUE(validate(right).empty());
  const Model both = mirrorSide(right);
  ASSERT_TRUE(validate(both).empty());
  EXPECT_EQ(both.bodies.size(), 2 * right.bodies.size() - 1);
  EXPECT_EQ(both.wires.size(), 2 * right.wires.size());
  EXPECT_EQ(both.markers.size(), 2 * right.markers.size());
  EXPECT_EQ(both.virtual_links.size(), 2 * right.virtual_links.size());
  // Idempotent: regenerating the left side from the right gives the same model.
  EXPECT_EQ(writeModel(mirrorSide(both)), writeModel(both));
  // The left shoulder's range of rx is the mirrored one.
  const Joint& sl = both.joints[both.findJoint("shoulder_l")];
  ASSERT_EQ(sl.ranges.size(), 1u);
  EXPECT_EQ(sl.ranges[0].min, -0.2);
  EXPECT_EQ(sl.ranges[0].max, 0.5);
  EXPECT_EQ(both.bodies[both.findBody("humerus_l")].region, "arm_l");
  EXPECT_EQ(both.wires[both.findWire("annular_ligament_l")].points[1].body, "vl_annular_l");
  // Both sides at mirrored poses have equal lengths: right wire at pose c = left wire at the
  // mirrored pose of the mirrored (whole) model.
  SomatoSystem sys(both);
  StateWireKinematics kin(sys);
  const Topology& t = sys.topology();
  std::mt19937 rng(5);
  Eigen::VectorXd c = defaultCoordinates(both, t);
  for (const Link& L : t.links)
    if (L.type == JointType::Ball)
      c.segment<3>(L.coord_offset) = test::randomRotationVector(rng, 1.0);
  for (int i = 0; i < t.ncoord; ++i) {  // left coordinates = mirrored right ones
    const std::string& name = t.coordinate_names[i];
    const std::string joint = name.substr(0, name.rfind('.'));
    if (!hasSuffix(joint, "_l")) continue;
    const std::string comp = name.substr(name.rfind('.') + 1);
    const int j = t.findCoordinate(mirrorName(joint, {}) + "." + comp);
    ASSERT_GE(j, 0);
    c[i] = (comp == "rx" || comp == "ry" || comp == "pz") ? -c[j] : c[j];
  }
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, c);
  sys.system().realize(s, SimTK::Stage::Position);
  kin.compute(s, false);
  int compared = 0;
  for (size_t w = 0; w < both.wires.size(); ++w) {
    if (!hasSuffix(both.wires[w].name, "_r")) continue;
    const int l = both.findWire(mirrorName(both.wires[w].name, {}));
    ASSERT_GE(l, 0);
    EXPECT_NEAR(kin.data().length_m[w], kin.data().length_m[l], 1e-12) << both.wires[w].name;
    ++compared;
  }
  EXPECT_EQ(compared, static_cast<int>(right.wires.size()));
}

// Every field of two joint limits, exactly.
}  // namespace mirror_kinematics_test
}  // namespace somato
