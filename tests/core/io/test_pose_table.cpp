// Tests of core/src/io/pose_table.cpp: pose and speed tables mapped onto a model.
#include <somato/core/io/osim_import.h>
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

// The coordinate layout of an imported (custom-joint) model as docs/opensim.md gives it: one
// pose coordinate and one generalized speed per JointCoordinate, named by it.
Topology coordinateLayout(const Model& m) {
  Topology t;
  for (const Joint& j : m.joints)
    for (const JointCoordinate& c : j.coordinates) {
      t.coordinate_names.push_back(c.name);
      t.dof_names.push_back(c.name);
    }
  t.ncoord = t.ndof = static_cast<int>(t.coordinate_names.size());
  return t;
}

// OpenSim IK output with the old SIMM header (no inDegrees line: degrees), 23 coordinates
// and 141 marker and force columns next to them.
TEST(PoseTable, OpenSimCoordinatesOfGait2392) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  const std::string folder = dir + "/opensim/gait2392_pipeline/";
  const Model m = importOsim(folder + "subject01_simbody.osim").model;
  const Topology t = coordinateLayout(m);
  ASSERT_EQ(t.ncoord, 23);
  const Table tab = readSto(folder + "subject01_walk1_ik.mot");
  ASSERT_TRUE(tab.in_degrees);
  ASSERT_EQ(tab.rows(), 211);
  // Without skipping, the marker columns are errors.
  EXPECT_THROW(poseCoordinatesFromTable(tab, m, t, "ik.mot"), InputError);
  std::vector<std::string> skipped;
  PoseTableOptions options;
  options.skip_unknown_columns = true;
  const Eigen::MatrixXd q = poseCoordinatesFromTable(tab, m, t, "ik.mot", options, &skipped);
  EXPECT_EQ(skipped.size(), 164u - 23u);
  EXPECT_EQ(skipped.front(), "R.ASIS_tx");
  ASSERT_EQ(q.rows(), 211);
  // First row of the file: knee_angle_r -19.88552911045664800000 deg, pelvis_tx 0.589... m.
  EXPECT_DOUBLE_EQ(q(0, t.findCoordinate("knee_angle_r")), -19.88552911045664800000 * M_PI / 180);
  EXPECT_DOUBLE_EQ(q(0, t.findCoordinate("hip_flexion_r")), 19.25296658866297500000 * M_PI / 180);
  EXPECT_DOUBLE_EQ(q(0, t.findCoordinate("pelvis_tx")), 0.58979038325851030000);
  EXPECT_DOUBLE_EQ(q(0, t.findCoordinate("pelvis_ty")), 1.03317669587242710000);
  // Over the trial the right knee reaches -70.18 deg (../shared/data/opensim/README.md).
  EXPECT_NEAR(q.col(t.findCoordinate("knee_angle_r")).minCoeff() * 180 / M_PI, -70.18, 0.005);
  // Speeds by the same names convert the same way.
  const Eigen::MatrixXd u = speedsFromTable(tab, m, t, "ik.mot", options);
  EXPECT_DOUBLE_EQ(u(0, t.findDof("knee_angle_r")), q(0, t.findCoordinate("knee_angle_r")));
}

// The arm26 core test's IK output: SIMM header, marker columns; and the tutorial's, which
// says inDegrees=yes.
TEST(PoseTable, OpenSimCoordinatesOfArm26) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  const std::string folder = dir + "/opensim/";
  const Model m = importOsim(folder + "arm26_core_test/arm26.osim").model;
  const Topology t = coordinateLayout(m);
  PoseTableOptions options;
  options.skip_unknown_columns = true;
  std::vector<std::string> skipped;
  const Table core = readSto(folder + "arm26_core_test/arm26_InverseKinematics.mot");
  const Eigen::MatrixXd q = poseCoordinatesFromTable(core, m, t, "ik.mot", options, &skipped);
  EXPECT_EQ(skipped.size(), 9u);  // three markers' x, y, z
  ASSERT_EQ(q.rows(), 121);
  EXPECT_DOUBLE_EQ(q(0, t.findCoordinate("r_elbow_flex")), 0.89932091 * M_PI / 180);
  EXPECT_DOUBLE_EQ(q(0, t.findCoordinate("r_shoulder_elev")), -0.36571172 * M_PI / 180);
  EXPECT_NEAR(q.col(t.findCoordinate("r_elbow_flex")).maxCoeff() * 180 / M_PI, 90.11, 0.005);
  const Table tut = readSto(folder + "arm26_tutorial/arm26_InverseKinematics.mot");
  const Eigen::MatrixXd q4 = poseCoordinatesFromTable(tut, m, t, "tut.mot");
  EXPECT_NEAR(q4.col(t.findCoordinate("r_elbow_flex")).maxCoeff() * 180 / M_PI, 90.17, 0.005);
  // In radians (inDegrees=no) nothing converts.
  Table rad = tut;
  rad.in_degrees = false;
  EXPECT_DOUBLE_EQ(poseCoordinatesFromTable(rad, m, t, "r.sto")(5, 1), tut.data(5, 1));
}

}  // namespace pose_table_test
}  // namespace somato
