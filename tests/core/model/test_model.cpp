// Tests of core/src/model/model.cpp: lookups, names of enums, rotation vectors.
#include <somato/core/model/model.h>

#include "test_support.h"

#include <Eigen/Geometry>
#include <random>

namespace somato {
namespace {

TEST(Model, FindByName) {
  Model m;
  m.bodies.resize(2);
  m.bodies[0].name = "humerus";
  m.bodies[1].name = "ulna";
  m.wires.resize(1);
  m.wires[0].name = "biceps";
  EXPECT_EQ(m.findBody("ulna"), 1);
  EXPECT_EQ(m.findBody("radius"), -1);
  EXPECT_EQ(m.findWire("biceps"), 0);
  EXPECT_EQ(m.findJoint("biceps"), -1);
}

TEST(Model, DofCountsAndNames) {
  EXPECT_EQ(dofCount(JointType::Free), 6);
  EXPECT_EQ(dofCount(JointType::Ball), 3);
  EXPECT_EQ(dofCount(JointType::Pin), 1);
  EXPECT_EQ(dofCount(JointType::Weld), 0);
  EXPECT_STREQ(toString(JointType::Ball), "ball");
  EXPECT_STREQ(toString(WireKind::Ligament), "ligament");
  EXPECT_STREQ(toString(Geometry::Shape::Capsule), "capsule");
}

TEST(Model, RotationVectorMatchesAngleAxis) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 100; ++i) {
    Vec3 axis(u(rng), u(rng), u(rng));
    axis.normalize();
    const double angle = 3.14 * std::abs(u(rng));
    const Mat3 R = rotationFromVector(axis * angle);
    EXPECT_LE((R - Eigen::AngleAxisd(angle, axis).toRotationMatrix()).norm(), 1e-14);
    EXPECT_LE((vectorFromRotation(R) - axis * angle).norm(), 1e-12);
  }
  EXPECT_EQ(rotationFromVector(Vec3::Zero()), Mat3::Identity());
  EXPECT_EQ(vectorFromRotation(Mat3::Identity()), Vec3::Zero());
  // Near pi the result keeps the angle (sign of the axis is arbitrary there).
  const Vec3 r = vectorFromRotation(rotationFromVector(Vec3(0, 0, M_PI - 1e-9)));
  EXPECT_NEAR(r.norm(), M_PI - 1e-9, 1e-9);
  // Tiny angles are accurate to relative precision.
  const Vec3 tiny(1e-9, -2e-9, 3e-9);
  EXPECT_LE((vectorFromRotation(rotationFromVector(tiny)) - tiny).norm(), 1e-22);
}

TEST(Model, AngularVelocityFromRotationVectorRateMatchesFiniteDifference) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 50; ++i) {
    const Vec3 r = (i == 0 ? 1e-6 : 2.5) * Vec3(u(rng), u(rng), u(rng));
    const Vec3 rdot(u(rng), u(rng), u(rng));
    const double h = 1e-6;
    // dR/dt R^T = [w]x  (central difference of R(t) = exp(r + t rdot)).
    const Mat3 dR = (rotationFromVector(r + h * rdot) - rotationFromVector(r - h * rdot)) / (2 * h);
    const Mat3 W = dR * rotationFromVector(r).transpose();
    const Vec3 w_fd(W(2, 1), W(0, 2), W(1, 0));
    EXPECT_LE((angularVelocityFromRotationVectorRate(r, rdot) - w_fd).norm(), 1e-8);
  }
}

}  // namespace
}  // namespace somato
