// SO(3) exp/log and the left Jacobian (somato/core/math/so3.h).
#include <somato/core/math/so3.h>

#include <Eigen/Geometry>
#include <cmath>

namespace somato {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

Mat3 rotationFromVector(const Vec3& r) {
  const double angle = r.norm();
  if (angle < 1e-300) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

Vec3 vectorFromRotation(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-300) return Vec3::Zero();
  const double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() * (angle / s);
}

Mat3 leftJacobian(const Vec3& r) {
  const double t = r.norm();
  const Mat3 S = skew(r);
  double a, b;  // (1 - cos t) / t^2 and (t - sin t) / t^3, with series near 0
  if (t < 1e-4) {
    a = 0.5 - t * t / 24;
    b = 1.0 / 6 - t * t / 120;
  } else {
    a = (1 - std::cos(t)) / (t * t);
    b = (t - std::sin(t)) / (t * t * t);
  }
  return Mat3::Identity() + a * S + b * S * S;
}

Mat3 leftJacobianInverse(const Vec3& r) {
  const double t = r.norm();
  const Mat3 S = skew(r);
  double c;  // coefficient of S^2: 1/t^2 - (1 + cos t) / (2 t sin t)
  if (t < 1e-4)
    c = 1.0 / 12 + t * t / 720;
  else
    c = 1 / (t * t) - (1 + std::cos(t)) / (2 * t * std::sin(t));
  return Mat3::Identity() - 0.5 * S + c * S * S;
}

Vec3 angularVelocityFromRotationVectorRate(const Vec3& r, const Vec3& rdot) {
  return leftJacobian(r) * rdot;
}

}  // namespace somato
