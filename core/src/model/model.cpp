#include <somato/core/model/model.h>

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
int Model::findContactPoint(const std::string& n) const {
  return findByName(contact_points, n);
}
int Model::findJointLimit(const std::string& joint) const {
  for (size_t i = 0; i < joint_limits.size(); ++i)
    if (joint_limits[i].joint == joint) return static_cast<int>(i);
  return -1;
}

const char* toString(JointType t) {
  switch (t) {
    case JointType::Free:
      return "free";
    case JointType::Ball:
      return "ball";
    case JointType::Pin:
      return "pin";
    case JointType::Weld:
      return "weld";
    case JointType::Custom:
      return "custom";
  }
  return "?";
}

const char* toString(WireKind k) {
  switch (k) {
    case WireKind::Muscle:
      return "muscle";
    case WireKind::Tendon:
      return "tendon";
    case WireKind::Ligament:
      return "ligament";
  }
  return "?";
}

const char* toString(Geometry::Shape s) {
  switch (s) {
    case Geometry::Shape::Sphere:
      return "sphere";
    case Geometry::Shape::Capsule:
      return "capsule";
    case Geometry::Shape::Cylinder:
      return "cylinder";
    case Geometry::Shape::Box:
      return "box";
    case Geometry::Shape::Ellipsoid:
      return "ellipsoid";
  }
  return "?";
}

int dofCount(JointType t) {
  switch (t) {
    case JointType::Free:
      return 6;
    case JointType::Ball:
      return 3;
    case JointType::Pin:
      return 1;
    case JointType::Weld:
      return 0;
    case JointType::Custom:
      return -1;  // per joint: dofCount(const Joint&)
  }
  return 0;
}

int dofCount(const Joint& j) {
  return j.type == JointType::Custom ? static_cast<int>(j.coordinates.size()) : dofCount(j.type);
}

const char* toString(WrapSurface::Shape s) {
  switch (s) {
    case WrapSurface::Shape::Cylinder:
      return "cylinder";
    case WrapSurface::Shape::Sphere:
      return "sphere";
    case WrapSurface::Shape::Ellipsoid:
      return "ellipsoid";
    case WrapSurface::Shape::Torus:
      return "torus";
  }
  return "?";
}

int Model::findWrapSurface(const std::string& n) const {
  for (size_t i = 0; i < wrap_surfaces.size(); ++i)
    if (wrap_surfaces[i].name == n) return static_cast<int>(i);
  return -1;
}

}  // namespace somato
