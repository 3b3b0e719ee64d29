// Tests of core/residual_rows.cpp: the six rows of every skeletal free joint (FreeJoints) or of
// the free joint to ground only (Root), never a virtual link's.
#include <somato/core/distribution/residual_rows.h>
#include <somato/core/model/model_xml.h>

#include <gtest/gtest.h>

#include "test_support.h"

namespace somato {
namespace residual_rows_test {

TEST(ResidualRows, FreeJointsOnly) {
  const Model human = loadModel(test::modelPath("human53.xml"));
  const Topology topo = buildTopology(human);
  const std::vector<int> rows = residualDofs(topo);
  std::vector<int> expected;
  for (const Link& L : topo.links) {
    if (L.is_virtual) continue;
    if (L.type == JointType::Free)
      for (int i = 0; i < 6; ++i) expected.push_back(L.dof_offset + i);
  }
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(rows, expected);
  const Eigen::VectorXd a = distributedDofWeights(topo);
  ASSERT_EQ(a.size(), topo.ndof);
  EXPECT_EQ(a.sum(), topo.ndof - static_cast<double>(rows.size()));
  for (int d : rows) EXPECT_EQ(a[d], 0.0);
  EXPECT_TRUE(residualDofs(topo, ResidualRows::None).empty());
  EXPECT_EQ(distributedDofWeights(topo, ResidualRows::None), Eigen::VectorXd::Ones(topo.ndof));
  // A fixed-base arm (its virtual links have free mobilizers) has none.
  const Model arm = loadModel(test::modelPath("arm_biceps.xml"));
  EXPECT_TRUE(residualDofs(buildTopology(arm)).empty());
}

TEST(ResidualRows, RootIsOnlyTheFreeJointToGround) {
  Model human = loadModel(test::modelPath("human53.xml"));
  const Topology topo = buildTopology(human);
  const int pelvis = topo.findLink("pelvis");
  const int chest = topo.findLink("chest");
  ASSERT_GE(pelvis, 0);
  ASSERT_GE(chest, 0);
  ASSERT_EQ(topo.links[pelvis].parent, -1);
  ASSERT_EQ(topo.links[chest].type, JointType::Free);  // thorax: an interior free joint
  std::vector<int> expected;
  for (int i = 0; i < 6; ++i) expected.push_back(topo.links[pelvis].dof_offset + i);
  EXPECT_EQ(residualDofs(topo, ResidualRows::Root), expected);
  EXPECT_EQ(residualDofs(human, topo, ResidualRows::Root), expected);
  // FreeJoints (the paper's rule) still holds both.
  const std::vector<int> both = residualDofs(topo, ResidualRows::FreeJoints);
  EXPECT_EQ(both.size(), 12u);
  EXPECT_EQ(residualDofs(human, topo, ResidualRows::FreeJoints), both);
  const Eigen::VectorXd a = distributedDofWeights(topo, ResidualRows::Root);
  ASSERT_EQ(a.size(), topo.ndof);
  EXPECT_EQ(a.sum(), topo.ndof - 6.0);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(a[topo.links[pelvis].dof_offset + i], 0.0);
    EXPECT_EQ(a[topo.links[chest].dof_offset + i], 1.0);
  }
  // Default unchanged: FreeJoints.
  EXPECT_EQ(residualDofs(topo), both);
  // A fixed body (welded to ground): the weld carries the external wrench, no row is residual.
  human.fixed_bodies.push_back(FixedBody{"head", {}});
  EXPECT_TRUE(residualDofs(human, topo, ResidualRows::Root).empty());
  EXPECT_EQ(distributedDofWeights(human, topo, ResidualRows::Root),
            Eigen::VectorXd::Ones(topo.ndof));
  EXPECT_EQ(residualDofs(human, topo, ResidualRows::FreeJoints), both);  // the paper's rule
  // A fixed-base arm: its joint to ground is anatomical, not residual.
  const Model arm = loadModel(test::modelPath("arm_biceps.xml"));
  EXPECT_TRUE(residualDofs(buildTopology(arm), ResidualRows::Root).empty());
}

TEST(ResidualRows, ATranslatingCustomJointToGroundIsTheFloatingBase) {
  // An imported OpenSim gait model's shape: a planar pelvis (tilt, tx, ty) on a custom joint
  // to ground and a custom knee that only rotates.
  const Model m = parseModel(R"(<somato_model version="1" name="planar">
  <body name="pelvis" mass="10" com="0 0 0" inertia="0.1 0.1 0.1"/>
  <body name="shank" mass="3" com="0 -0.2 0" inertia="0.05 0.006 0.05"/>
  <joint name="ground_pelvis" type="custom" parent="ground" child="pelvis">
    <coordinate name="pelvis_tilt"/>
    <coordinate name="pelvis_tx" rotational="false"/>
    <coordinate name="pelvis_ty" rotational="false"/>
    <rotation axis="0 0 1" coordinate="pelvis_tilt"/><rotation axis="1 0 0"/><rotation axis="0 1 0"/>
    <translation axis="1 0 0" coordinate="pelvis_tx"/><translation axis="0 1 0" coordinate="pelvis_ty"/>
    <translation axis="0 0 1"/>
  </joint>
  <joint name="knee" type="custom" parent="pelvis" child="shank">
    <coordinate name="knee_angle"/>
    <rotation axis="0 0 1" coordinate="knee_angle"/><rotation axis="1 0 0"/><rotation axis="0 1 0"/>
    <translation axis="1 0 0"/><translation axis="0 1 0"/><translation axis="0 0 1"/>
  </joint>
</somato_model>)");
  const Topology topo = buildTopology(m);
  const std::vector<int> expected = {topo.findDof("pelvis_tilt"), topo.findDof("pelvis_tx"),
                                     topo.findDof("pelvis_ty")};
  EXPECT_EQ(residualDofs(topo, ResidualRows::Root), expected);
  EXPECT_EQ(residualDofs(topo, ResidualRows::FreeJoints), expected);
  EXPECT_EQ(distributedDofWeights(topo, ResidualRows::Root)[topo.findDof("knee_angle")], 1.0);
}

}  // namespace residual_rows_test
}  // namespace somato
