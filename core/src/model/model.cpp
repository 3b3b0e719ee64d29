#include <somato/core/model/model.h>

#include <Eigen/Geometry>
#include <cmath>

namespace somato {

namespace {
template <class T>
int findByName(const std::vector<T>& items, const std::string& name) {
  for (size_t i = 0; i < items.size(); ++i)
    if (items[i].name == name) return static_cast<int>(i);
  return -1;
}
}  // namespace

int Model::findBody(const std::string& n) const { return findByName(bodies, n); }
int Model::findJoint(const std::string& n) const { return findByName(joints, n); }
int Model::findVirtualLink(const std::string& n) const { return findByName(virtual_links, n); }
int Model::findWire(const std::string& n) const { return findByName(wires, n); }
int Model::findCartilage(const std::string& n) const { return findByName(cartilages, n); }
int Model::findMarker(const std::string& n) const { return findByName(markers, n); }
int Model::findJointLimit(const std::string& joint) const {
  for (size_t i = 0; i < joint_limits.size(); ++i)
    if (joint_limits[i].joint == joint) return static_cast<int>(i);
  return -1;
}

const char* toString(JointType t) {
  switch (t) {
    case JointType::Free: return "free";
    case JointType::Ball: return "ball";
    case JointType::Pin: return "pin";
    case JointType::Weld: return "weld";
  }
  return "?";
}

const char* toString(WireKind k) {
  switch (k) {
    case WireKind::Muscle: return "muscle";
    case WireKind::Tendon: return "tendon";
    case WireKind::Ligament: return "ligament";
  }
  return "?";
}

const char* toString(Geometry::Shape s) {
  switch (s) {
    case Geometry::Shape::Sphere: return "sphere";
    case Geometry::Shape::Capsule: return "capsule";
    case Geometry::Shape::Cylinder: return "cylinder";
    case Geometry::Shape::Box: return "box";
    case Geometry::Shape::Ellipsoid: return "ellipsoid";
  }
  return "?";
}

int dofCount(JointType t) {
  switch (t) {
    case JointType::Free: return 6;
    case JointType::Ball: return 3;
    case JointType::Pin: return 1;
    case JointType::Weld: return 0;
  }
  return 0;
}

Mat3 rotationFromVector(const Vec3& r) {
  const double angle = r.norm();
  if (angle < 1e-300) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

Vec3 vectorFromRotation(const Mat3& R) {
  // Via the quaternion: accurate near 0 and near pi (unlike acos of the trace).
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-300) return Vec3::Zero();
  const double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() * (angle / s);
}

Vec3 angularVelocityFromRotationVectorRate(const Vec3& r, const Vec3& rdot) {
  const double t = r.norm();
  Mat3 K;
  K << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
  double a, b;  // (1-cos t)/t^2 and (t-sin t)/t^3, with series near 0
  if (t < 1e-4) {
    const double t2 = t * t;
    a = 0.5 - t2 / 24.0;
    b = 1.0 / 6.0 - t2 / 120.0;
  } else {
    a = (1 - std::cos(t)) / (t * t);
    b = (t - std::sin(t)) / (t * t * t);
  }
  return (Mat3::Identity() + a * K + b * K * K) * rdot;
}

}  // namespace somato
