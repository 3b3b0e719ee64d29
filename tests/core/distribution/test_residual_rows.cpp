// Tests of core/residual_rows.cpp: the six rows of every skeletal free joint, never a
// virtual link's.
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

}  // namespace residual_rows_test
}  // namespace somato
