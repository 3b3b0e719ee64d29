// Tests of core/src/io/pose_table.cpp: pose and speed tables mapped onto a model.
#include <somato/core/io/pose_table.h>

#include "random_model.h"
#include "test_support.h"

namespace somato {
namespace pose_table_test {

TEST(PoseTable, NamedColumnsDefaultsAndDegrees) {
  test::RandomModelSpec spec;
  spec.bodies = 12;
  const Model m = test::makeRandomModel(spec, 2);
  const Topology t = buildTopology(m);
  const Eigen::VectorXd c0 = defaultCoordinates(m, t);
  int pin = -1, ball = -1;
  for (const Link& L : t.links) {
    if (L.type == JointType::Pin && pin < 0) pin = L.coord_offset;
    if (L.type == JointType::Ball && ball < 0) ball = L.coord_offset;
  }
  ASSERT_GE(pin, 0);
  ASSERT_GE(ball, 0);
  Table tab;
  tab.labels = {t.coordinate_names[pin], t.coordinate_names[ball + 1]};
  tab.time_s = Eigen::Vector2d(0, 0.01);
  tab.data.resize(2, 2);
  tab.data << 90, 1, 45, 2;
  tab.in_degrees = true;
  const Eigen::MatrixXd q = poseCoordinatesFromTable(tab, m, t, "p.sto");
  ASSERT_EQ(q.rows(), 2);
  ASSERT_EQ(q.cols(), t.ncoord);
  EXPECT_DOUBLE_EQ(q(0, pin), M_PI / 2);
  EXPECT_DOUBLE_EQ(q(1, ball + 1), 2 * M_PI / 180);
  EXPECT_DOUBLE_EQ(q(1, ball), c0[ball]);  // omitted: default pose
  tab.in_degrees = false;
  EXPECT_DOUBLE_EQ(poseCoordinatesFromTable(tab, m, t, "p.sto")(0, pin), 90.0);
}

TEST(PoseTable, UnknownColumnsAreAllNamed) {
  const Model m = test::makeRandomModel({}, 2);
  const Topology t = buildTopology(m);
  Table tab;
  tab.labels = {"elbow.flex", t.coordinate_names[0], "knee.angle"};
  tab.time_s = Eigen::VectorXd::Zero(1);
  tab.data = Eigen::MatrixXd::Zero(1, 3);
  try {
    poseCoordinatesFromTable(tab, m, t, "motion.sto");
    FAIL();
  } catch (const InputError& e) {
    ASSERT_EQ(e.problems().size(), 2u);
    const std::string what = e.what();
    EXPECT_NE(what.find("motion.sto"), std::string::npos) << what;
    EXPECT_NE(what.find("elbow.flex"), std::string::npos) << what;
    EXPECT_NE(what.find("knee.angle"), std::string::npos) << what;
  }
}

TEST(PoseTable, SpeedsDefaultToZero) {
  const Model m = test::makeRandomModel({}, 2);
  const Topology t = buildTopology(m);
  Table tab;
  tab.labels = {t.dof_names[1]};
  tab.time_s = Eigen::VectorXd::Zero(1);
  tab.data = Eigen::MatrixXd::Constant(1, 1, 3.5);
  const Eigen::MatrixXd u = speedsFromTable(tab, t, "u.sto");
  EXPECT_EQ(u(0, 1), 3.5);
  EXPECT_EQ(u.row(0).cwiseAbs().sum(), 3.5);
  tab.labels = {t.coordinate_names[0] + "x"};
  EXPECT_THROW(speedsFromTable(tab, t, "u.sto"), InputError);
}

}  // namespace pose_table_test
}  // namespace somato
