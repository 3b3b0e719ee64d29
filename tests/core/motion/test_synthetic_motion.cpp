// Tests of core/synthetic_motion.cpp: the oscillation of every skeletal coordinate, virtual
// links at their default, speeds against finite differences of the coordinates.
#include <somato/core/model/model.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/model/topology.h>
#include <somato/core/motion/synthetic_motion.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>

namespace somato {
namespace synthetic_motion_test {

TEST(SyntheticMotion, FramesCoordinatesAndVirtualLinks) {
  const Model model = loadModel(test::modelPath("arm_biceps.xml"));
  const Topology topo = buildTopology(model);
  const SyntheticMotion synth(model, topo);
  const SampledMotion m = synth.sample(0.5, 100);
  ASSERT_EQ(m.time_s.size(), 51);
  EXPECT_EQ(m.coordinates.cols(), topo.ncoord);
  EXPECT_EQ(m.speeds.cols(), topo.ndof);
  EXPECT_DOUBLE_EQ(m.time_s[50], 0.5);
  const Eigen::VectorXd c0 = defaultCoordinates(model, topo);
  for (const Link& L : topo.links)
    for (int k = 0; k < L.coord_count; ++k) {
      const int i = L.coord_offset + k;
      const double spread = m.coordinates.col(i).maxCoeff() - m.coordinates.col(i).minCoeff();
      if (L.is_virtual) {
        EXPECT_EQ(spread, 0.0) << topo.coordinate_names[i];
        EXPECT_EQ(m.coordinates(7, i), c0[i]);
      } else {
        EXPECT_GT(spread, 1e-3) << topo.coordinate_names[i];
      }
    }
  for (const Link& L : topo.links)
    if (L.is_virtual) {
      EXPECT_EQ(m.speeds.middleCols(L.dof_offset, L.dof_count).cwiseAbs().maxCoeff(), 0.0);
    }
  EXPECT_THROW(synth.sample(0, 100), std::invalid_argument);
  EXPECT_THROW(synth.sample(1, -1), std::invalid_argument);
}

// u is the exact generalized speed: for a rotation vector w = J_left(r) rdot, i.e.
// dR/dt = [w]x R, checked by central differences of R(r(t)); pins and translations qdot.
TEST(SyntheticMotion, SpeedsAreTheDerivativeOfTheCoordinates) {
  const Model model = loadModel(test::modelPath("human53.xml"));
  const Topology topo = buildTopology(model);
  const SyntheticMotion synth(model, topo);
  const double t = 0.37, h = 1e-6;
  Eigen::VectorXd q, u, qa, ua, qb, ub;
  synth.evaluate(t, q, u);
  synth.evaluate(t - h, qa, ua);
  synth.evaluate(t + h, qb, ub);
  ASSERT_EQ(q.size(), topo.ncoord);
  ASSERT_EQ(u.size(), topo.ndof);
  double worst = 0;
  for (const Link& L : topo.links) {
    const int c = L.coord_offset, d = L.dof_offset;
    if (L.type == JointType::Pin)
      worst = std::max(worst, std::abs(u[d] - (qb[c] - qa[c]) / (2 * h)));
    if (L.type == JointType::Ball || L.type == JointType::Free) {
      const Mat3 R = rotationFromVector(q.segment<3>(c));
      const Mat3 Rdot =
          (rotationFromVector(qb.segment<3>(c)) - rotationFromVector(qa.segment<3>(c))) / (2 * h);
      const Mat3 W = Rdot * R.transpose();  // [w]x
      const Vec3 w(W(2, 1), W(0, 2), W(1, 0));
      worst = std::max(worst, (u.segment<3>(d) - w).cwiseAbs().maxCoeff());
    }
    if (L.type == JointType::Free)
      worst = std::max(
          worst, (u.segment<3>(d + 3) - (qb.segment<3>(c + 3) - qa.segment<3>(c + 3)) / (2 * h))
                     .cwiseAbs()
                     .maxCoeff());
  }
  EXPECT_LT(worst, 1e-6);
}

}  // namespace synthetic_motion_test
}  // namespace somato
