// Tests of core/src/model/custom_joint.cpp and the custom-joint parts of topology.cpp,
// mirror.cpp, synthetic_motion.cpp, filter.cpp and mjcf_export.cpp.
#include <somato/core/io/mjcf_export.h>
#include <somato/core/model/custom_joint.h>
#include <somato/core/model/mirror.h>
#include <somato/core/model/topology.h>
#include <somato/core/motion/synthetic_motion.h>

#include "custom_joint_model.h"
#include "test_support.h"

#include <Eigen/Geometry>
#include <cstdio>
#include <random>

namespace somato {
namespace custom_joint_test {

const Joint& joint(const Model& m, const std::string& name) { return m.joints[m.findJoint(name)]; }

/// R_FM, p_FM straight from the Joint's own (unreplaced) axes and functions.
void rawTransform(const Joint& j, const double* q, Mat3& R, Vec3& p) {
  auto value = [&](const TransformAxis& t) {
    for (size_t i = 0; i < j.coordinates.size(); ++i)
      if (j.coordinates[i].name == t.coordinate) return t.function.value(q[i]);
    return t.function.value(0);
  };
  R = Mat3::Identity();
  for (const TransformAxis& t : j.rotations)
    R = R * Eigen::AngleAxisd(value(t), t.axis.normalized()).toRotationMatrix();
  p = Vec3::Zero();
  for (const TransformAxis& t : j.translations) p += value(t) * t.axis.normalized();
}

TEST(CustomJoint, ReplacedAxesAreIndependentAndLeaveTheMotionUnchanged) {
  const Model m = test::customLegModel();
  const CustomJointMap map = resolveCustomJoint(joint(m, "hip"));
  for (int first : {0, 3})
    for (int a = 0; a < 3; ++a)
      for (int b = a + 1; b < 3; ++b)
        EXPECT_GT(map.axis[first + a].cross(map.axis[first + b]).norm(), 0.99);
  EXPECT_LT((map.axis[2] - Vec3::UnitY()).norm(), 1e-15);  // Z x X
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int trial = 0; trial < 10; ++trial) {
    const double q[2] = {U(rng), U(rng)};
    Mat3 R, R0;
    Vec3 p, p0;
    customJointTransform(map, q, R, p);
    rawTransform(joint(m, "hip"), q, R0, p0);
    EXPECT_LT((R - R0).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LT((p - p0).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(CustomJoint, TwistsMatchDifferencesOfTheTransform) {
  const Model m = test::customLegModel();
  double worst = 0;
  for (const char* name : {"hip", "knee", "ankle"}) {
    const CustomJointMap map = resolveCustomJoint(joint(m, name));
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> U(-0.9, 0.4);
    for (int trial = 0; trial < 5; ++trial) {
      double q[6];
      for (int i = 0; i < map.ncoord; ++i) q[i] = U(rng);
      Vec3 w[6], v[6];
      customJointTwists(map, q, w, v);
      for (int i = 0; i < map.ncoord; ++i) {
        const double h = 1e-6;
        double qp[6], qm[6];
        std::copy(q, q + 6, qp);
        std::copy(q, q + 6, qm);
        qp[i] += h;
        qm[i] -= h;
        Mat3 Rp, Rm, R;
        Vec3 pp, pm, p;
        customJointTransform(map, qp, Rp, pp);
        customJointTransform(map, qm, Rm, pm);
        customJointTransform(map, q, R, p);
        const Mat3 Wx = (Rp - Rm) / (2 * h) * R.transpose();  // [w]x, in F
        const Vec3 w_fd(Wx(2, 1), Wx(0, 2), Wx(1, 0));
        const Vec3 v_fd = (pp - pm) / (2 * h);
        worst = std::max({worst, (w_fd - w[i]).norm(), (v_fd - v[i]).norm()});
      }
    }
  }
  std::printf("custom joints: twists vs differences of X_FM: %.3g\n", worst);
  EXPECT_LT(worst, 1e-8);
}

TEST(CustomJoint, BadJointsAreReportedWithTheirJointName) {
  Model m = test::customLegModel();
  Joint j = joint(m, "ankle");
  j.rotations[1].coordinate = "nope";
  test::expectInputError([&] { resolveCustomJoint(j); },
                         {"ankle", "rotation 2", "unknown coordinate 'nope'"});
  j = joint(m, "ankle");
  j.rotations[1].axis = j.rotations[0].axis;  // both move: cannot be replaced
  test::expectInputError([&] { resolveCustomJoint(j); },
                         {"ankle", "rotation 1 and rotation 2 are parallel"});
  j = joint(m, "knee");
  j.coordinates.push_back(j.coordinates[0]);
  j.coordinates.back().name = "idle";
  test::expectInputError([&] { resolveCustomJoint(j); }, {"'idle' moves no transform axis"});
  j = joint(m, "knee");
  j.coordinates[0].default_value = 1.0;  // outside [-2, 0.1]
  test::expectInputError([&] { resolveCustomJoint(j); }, {"knee", "outside its range"});
}

TEST(CustomJoint, TopologyNamesDofsByCoordinatesAndRejectsDuplicates) {
  Model m = test::customLegModel();
  const Topology t = buildTopology(m);
  ASSERT_EQ(t.ndof, 4);
  EXPECT_EQ(t.dof_names, (std::vector<std::string>{"hip_flex", "hip_add", "knee_angle",
                                                   "ankle_angle"}));
  EXPECT_EQ(t.coordinate_names, t.dof_names);
  const Eigen::VectorXd c = defaultCoordinates(m, t);
  EXPECT_EQ(c, Eigen::Vector4d(0.2, -0.1, -0.3, 0.1));
  EXPECT_EQ(t.dof_translation, std::vector<char>(4, 0));
  m.joints[m.findJoint("ankle")].coordinates[0].name = "knee_angle";
  m.joints[m.findJoint("ankle")].rotations[0].coordinate = "knee_angle";
  m.joints[m.findJoint("ankle")].rotations[1].coordinate = "knee_angle";
  m.joints[m.findJoint("ankle")].translations[0].coordinate = "knee_angle";
  test::expectInputError([&] { buildTopology(m); },
                         {"ankle", "coordinate name 'knee_angle'", "'knee'", "unique"});
}

TEST(CustomJoint, MirroredJointMovesAsTheMirrorImage) {
  Model m = test::customLegModel();
  for (Joint& j : m.joints) j.name += "_r";
  for (Joint& j : m.joints)
    for (JointCoordinate& c : j.coordinates) c.name += "_r";
  for (Joint& j : m.joints)
    for (auto* axes : {&j.rotations, &j.translations})
      for (TransformAxis& t : *axes)
        if (!t.coordinate.empty()) t.coordinate += "_r";
  const MirrorNames names;  // "_r" <-> "_l"
  const Joint r = joint(m, "ankle_r");
  const Joint l = mirrorJoint(r, names);
  EXPECT_EQ(l.coordinates[0].name, "ankle_angle_l");
  EXPECT_EQ(l.rotations[0].coordinate, "ankle_angle_l");
  const Mat3 S = Vec3(1, 1, -1).asDiagonal();
  const CustomJointMap mr = resolveCustomJoint(r), ml = resolveCustomJoint(l);
  for (double q : {-0.5, 0.0, 0.3}) {
    Mat3 Rr, Rl;
    Vec3 pr, pl;
    customJointTransform(mr, &q, Rr, pr);
    customJointTransform(ml, &q, Rl, pl);
    EXPECT_LT((Rl - S * Rr * S).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_LT((pl - S * pr).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(CustomJoint, SyntheticMotionStaysInRangesWithExactSpeeds) {
  const Model m = test::customLegModel();
  const Topology t = buildTopology(m);
  const SyntheticMotion synth(m, t);
  const SampledMotion s = synth.sample(3.0, 200.0);
  const Joint& knee = joint(m, "knee");
  const int k = t.findCoordinate("knee_angle");
  EXPECT_GE(s.coordinates.col(k).minCoeff(), knee.coordinates[0].min);
  EXPECT_LE(s.coordinates.col(k).maxCoeff(), knee.coordinates[0].max);
  EXPECT_GT(s.coordinates.col(k).maxCoeff() - s.coordinates.col(k).minCoeff(), 1.0);
  // u = dq/dt: central differences of the coordinates.
  double worst = 0;
  for (int f = 1; f + 1 < s.time_s.size(); ++f)
    for (int d = 0; d < t.ndof; ++d)
      worst = std::max(worst, std::abs((s.coordinates(f + 1, d) - s.coordinates(f - 1, d)) * 100.0 -
                                       s.speeds(f, d)));
  EXPECT_LT(worst, 2e-3);
}

TEST(CustomJoint, MjcfExportsHingeOnlyJointsAndNamesTheOthers) {
  Model m = test::customLegModel();
  try {
    exportMjcf(m);
    ADD_FAILURE() << "the spline knee cannot be exported";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joint 'hip'"), std::string::npos) << e.what();
  }
  // A hinge-only model: the hip with identity functions, the rest welded.
  Joint& hip = m.joints[m.findJoint("hip")];
  hip.rotations[1].function = ScalarFunction::linear(1, 0);
  for (const char* name : {"knee", "ankle"}) {
    Joint& j = m.joints[m.findJoint(name)];
    j.type = JointType::Weld;
    j.coordinates.clear();
  }
  const std::string xml = exportMjcf(m);
  EXPECT_NE(xml.find("<joint name=\"hip_flex\" type=\"hinge\" axis=\"0 0 1\"/>"), std::string::npos)
      << xml;
  EXPECT_NE(xml.find("<joint name=\"hip_add\" type=\"hinge\" axis=\"1 0 0\"/>"), std::string::npos);
  EXPECT_NE(xml.find("qpos=\"0.2 -0.1\""), std::string::npos);
}

}  // namespace custom_joint_test
}  // namespace somato
