// somato/core/math/so3.h -- rotations as rotation vectors: skew matrices, the SO(3)
// exponential and logarithm, and the left Jacobian and its inverse.
//
// A rotation vector r = theta * axis (rad) stands for R = exp([r]x), theta = |r|. Angular
// velocities w are expressed in the frame R maps *to* (dR/dt = [w]x R; for R = R_FM, w_FM in
// F: Simbody's ball and free generalized speeds). With the left Jacobian
//   J_l(r) = I + (1 - cos t)/t^2 [r]x + (t - sin t)/t^3 [r]x^2,   t = |r|,
// the rate of r and w are related by w = J_l(r) rdot, and to first order
//   exp(r + dr) = exp([J_l(r) dr]x) exp(r),   log(exp([e]x) exp(r)) = r + J_l(r)^-1 e.
// Near t = 0 the coefficients use their Taylor series (t < 1e-4), so every function is
// smooth there. J_l is singular at t = 2 pi; J_l^-1 is meant for t in [0, pi].
#pragma once

#include <Eigen/Core>

namespace somato {

/// [v]x, the matrix with [v]x a = v x a.
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

/// SO(3) exponential: the rotation matrix exp([r]x) of a rotation vector r (rad).
Eigen::Matrix3d rotationFromVector(const Eigen::Vector3d& r_rad);

/// SO(3) logarithm: the rotation vector (rad, angle in [0, pi]) of a rotation matrix. Computed
/// through the quaternion, so accurate near 0 and near pi (unlike acos of the trace).
Eigen::Vector3d vectorFromRotation(const Eigen::Matrix3d& R);

/// Left Jacobian J_l(r) of SO(3) (dimensionless): w = J_l(r) rdot.
Eigen::Matrix3d leftJacobian(const Eigen::Vector3d& r_rad);

/// Inverse of the left Jacobian: rdot = J_l(r)^-1 w, for |r| < 2 pi.
Eigen::Matrix3d leftJacobianInverse(const Eigen::Vector3d& r_rad);

/// Angular velocity w = J_l(r) rdot (rad/s, in the frame R maps to) from the rate of the
/// rotation vector r (for R = R_FM: w_FM in F, the ball/free generalized speeds).
Eigen::Vector3d angularVelocityFromRotationVectorRate(const Eigen::Vector3d& r_rad,
                                                      const Eigen::Vector3d& rdot_rad_per_s);

}  // namespace somato
