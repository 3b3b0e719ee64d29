// Tests of core/src/model/topology.cpp: link order, DOF layout and names, tree queries.
#include <somato/core/model/topology.h>

#include "random_model.h"
#include "test_support.h"

namespace somato {
namespace topology_test {

Model chain() {
  Model m;
  auto body = [&](const std::string& n) {
    Body b;
    b.name = n;
    b.mass_kg = 1;
    m.bodies.push_back(b);
  };
  body("a");
  body("b");
  body("c");
  auto joint = [&](const std::string& n, JointType t, const std::string& p, const std::string& c) {
    Joint j;
    j.name = n;
    j.type = t;
    j.parent = p;
    j.child = c;
    m.joints.push_back(j);
  };
  // File order puts a child before its parent: the sort must fix that, stably.
  joint("jc", JointType::Pin, "b", "c");
  joint("ja", JointType::Free, "ground", "a");
  joint("jb", JointType::Ball, "a", "b");
  VirtualLink v;
  v.name = "vl";
  v.parent = "c";
  v.default_pose.position_m = Vec3(1, 2, 3);
  m.virtual_links.push_back(v);
  return m;
}

TEST(Topology, StableTopologicalOrderAndDofLayout) {
  const Model m = chain();
  const Topology t = buildTopology(m);
  ASSERT_EQ(t.links.size(), 4u);
  EXPECT_EQ(t.links[0].name, "a");
  EXPECT_EQ(t.links[1].name, "b");
  EXPECT_EQ(t.links[2].name, "c");
  EXPECT_EQ(t.links[3].name, "vl");
  EXPECT_TRUE(t.links[3].is_virtual);
  EXPECT_EQ(t.ndof, 6 + 3 + 1 + 6);
  EXPECT_EQ(t.ncoord, t.ndof);
  const std::vector<std::string> names = {"ja.wx", "ja.wy", "ja.wz", "ja.vx",    "ja.vy", "ja.vz",
                                          "jb.wx", "jb.wy", "jb.wz", "jc.angle", "vl.wx", "vl.wy",
                                          "vl.wz", "vl.vx", "vl.vy", "vl.vz"};
  EXPECT_EQ(t.dof_names, names);
  EXPECT_EQ(t.coordinate_names[3], "ja.px");
  EXPECT_EQ(t.coordinate_names[9], "jc.angle");
  EXPECT_EQ(t.findDof("jc.angle"), 9);
  EXPECT_EQ(t.findCoordinate("vl.pz"), 15);
  EXPECT_EQ(t.findDof("nope"), -1);
  EXPECT_EQ(t.dof_link[9], 2);
}

TEST(Topology, TreeQueries) {
  const Topology t = buildTopology(chain());
  EXPECT_EQ(t.findLink("ground"), -1);
  EXPECT_EQ(t.findLink("zzz"), -2);
  EXPECT_EQ(t.commonAncestor(3, 1), 1);
  EXPECT_EQ(t.commonAncestor(-1, 2), -1);
  EXPECT_TRUE(t.isAncestorOrSelf(0, 3));
  EXPECT_FALSE(t.isAncestorOrSelf(3, 0));
  EXPECT_TRUE(t.isAncestorOrSelf(-1, 2));
  EXPECT_EQ(t.links[3].depth, 4);
}

TEST(Topology, DefaultCoordinates) {
  Model m = chain();
  m.joints[0].default_angle_rad = 0.25;
  m.joints[1].default_position_m = Vec3(0.1, 0.2, 0.3);
  const Topology t = buildTopology(m);
  const Eigen::VectorXd c = defaultCoordinates(m, t);
  EXPECT_DOUBLE_EQ(c[9], 0.25);
  EXPECT_DOUBLE_EQ(c[4], 0.2);
  EXPECT_DOUBLE_EQ(c[15], 3.0);
}

TEST(Topology, RejectsCycles) {
  Model m = chain();
  m.joints[1].parent = "c";  // a <- c <- b <- a
  EXPECT_THROW(buildTopology(m), std::invalid_argument);
}

TEST(Topology, RandomModelsParentsComeFirst) {
  for (unsigned seed = 1; seed < 20; ++seed) {
    const Topology t = buildTopology(test::makeRandomModel({}, seed));
    for (size_t k = 0; k < t.links.size(); ++k) EXPECT_LT(t.links[k].parent, int(k));
  }
}

}  // namespace topology_test
}  // namespace somato
