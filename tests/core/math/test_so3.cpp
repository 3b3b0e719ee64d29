// Tests of core/src/math/so3.cpp: skew, SO(3) exp/log, the left Jacobian and its inverse.
#include <somato/core/math/so3.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace somato {
namespace so3_test {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

TEST(So3, SkewIsTheCrossProduct) {
  const Vec3 v(0.3, -1.2, 2.5), a(-0.7, 0.4, 1.1);
  EXPECT_EQ(skew(v) * a, v.cross(a));
  EXPECT_EQ(skew(v).transpose(), -skew(v));
}

TEST(So3, ExpLogMatchAngleAxis) {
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

TEST(So3, AngularVelocityFromRotationVectorRateMatchesFiniteDifference) {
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

// Rotation vectors to check: across the series threshold (1e-4), moderate, and close to pi.
std::vector<Vec3> sampleVectors() {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3> out;
  for (double angle : {0.0, 1e-9, 3e-5, 9.9e-5, 1.01e-4, 1e-3, 0.3, 1.0, 2.0, 3.0, M_PI - 1e-3})
    for (int k = 0; k < 4; ++k) out.push_back(angle * Vec3(u(rng), u(rng), u(rng)).normalized());
  return out;
}

TEST(So3, LeftJacobianMatchesFiniteDifference) {
  // exp(r + h e_k) exp(r)^T = exp([h J_l(r) e_k]x) + O(h^2): column k of J_l is
  // d/dh log(exp(r + h e_k) exp(r)^T) at h = 0 (central difference).
  const double h = 1e-6;
  for (const Vec3& r : sampleVectors()) {
    const Mat3 RT = rotationFromVector(r).transpose();
    Mat3 fd;
    for (int k = 0; k < 3; ++k)
      fd.col(k) = (vectorFromRotation(rotationFromVector(r + h * Vec3::Unit(k)) * RT) -
                   vectorFromRotation(rotationFromVector(r - h * Vec3::Unit(k)) * RT)) /
                  (2 * h);
    EXPECT_LE((leftJacobian(r) - fd).norm(), 1e-8) << r.transpose();
  }
}

TEST(So3, LeftJacobianInverseMatchesFiniteDifference) {
  // log(exp([h e_k]x) R) = r + h J_l(r)^-1 e_k + O(h^2) (perturbation in the frame R maps to).
  const double h = 1e-6;
  for (const Vec3& r : sampleVectors()) {
    if (r.norm() > 3.0) continue;  // the log jumps at pi: keep r + dr inside the ball
    const Mat3 R = rotationFromVector(r);
    Mat3 fd;
    for (int k = 0; k < 3; ++k)
      fd.col(k) = (vectorFromRotation(rotationFromVector(h * Vec3::Unit(k)) * R) -
                   vectorFromRotation(rotationFromVector(-h * Vec3::Unit(k)) * R)) /
                  (2 * h);
    EXPECT_LE((leftJacobianInverse(r) - fd).norm(), 1e-8) << r.transpose();
  }
}

TEST(So3, LeftJacobianTimesItsInverseIsIdentity) {
  for (const Vec3& r : sampleVectors()) {
    EXPECT_LE((leftJacobian(r) * leftJacobianInverse(r) - Mat3::Identity()).norm(), 1e-12)
        << r.transpose();
    EXPECT_LE((leftJacobianInverse(r) * leftJacobian(r) - Mat3::Identity()).norm(), 1e-12);
  }
  // The series and the closed form agree at the switch.
  const Vec3 r = 1e-4 * Vec3(0.6, -0.8, 0).normalized();
  EXPECT_LE((leftJacobian(r * (1 - 1e-9)) - leftJacobian(r * (1 + 1e-9))).norm(), 1e-12);
  EXPECT_LE((leftJacobianInverse(r * (1 - 1e-9)) - leftJacobianInverse(r * (1 + 1e-9))).norm(),
            1e-12);
}

TEST(So3, ExpOfLogIsTheRotationNearZeroAndNearPi) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (double angle : {0.0, 1e-12, 1e-8, 1e-4, M_PI - 1e-6, M_PI - 1e-9, M_PI}) {
    for (int k = 0; k < 10; ++k) {
      const Vec3 axis = Vec3(u(rng), u(rng), u(rng)).normalized();
      const Mat3 R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
      const Vec3 r = vectorFromRotation(R);
      EXPECT_LE(r.norm(), M_PI + 1e-15);
      EXPECT_NEAR(r.norm(), angle, 1e-12);
      EXPECT_LE((rotationFromVector(r) - R).norm(), 1e-14) << angle;
    }
  }
}

TEST(So3, AngularVelocityIsTheLeftJacobianTimesTheRate) {
  const Vec3 rdot(0.2, -0.5, 0.9);
  for (const Vec3& r : sampleVectors())
    EXPECT_EQ(angularVelocityFromRotationVectorRate(r, rdot), Vec3(leftJacobian(r) * rdot));
}

}  // namespace so3_test
}  // namespace somato
