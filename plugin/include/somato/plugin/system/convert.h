// somato/plugin/system/convert.h -- conversions between somato's Eigen types and Simbody's.
#pragma once

#include <somato/core/model/model.h>

#include <Simbody.h>

namespace somato {

inline SimTK::Vec3 toSimTK(const Vec3& v) { return SimTK::Vec3(v.x(), v.y(), v.z()); }
inline Vec3 toEigen(const SimTK::Vec3& v) { return Vec3(v[0], v[1], v[2]); }

/// R must be orthonormal (it is not re-orthogonalised).
inline SimTK::Rotation toSimTK(const Mat3& R) {
  SimTK::Mat33 m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = R(i, j);
  return SimTK::Rotation(m, true);
}

inline Mat3 toEigen(const SimTK::Rotation& R) {
  const SimTK::Mat33& M = R.asMat33();
  Mat3 m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = M(i, j);
  return m;
}

/// X_PF from a model frame pose (position m, rotation vector rad).
inline SimTK::Transform toSimTK(const FramePose& X) {
  return SimTK::Transform(toSimTK(rotationFromVector(X.rotation_rad)), toSimTK(X.position_m));
}

}  // namespace somato
