// Left/right mirroring (see mirror.h).
#include <somato/core/model/mirror.h>

#include <somato/core/model/joint_limit.h>

#include <algorithm>

namespace somato {

Vec3 mirrorPoint(const Vec3& p) { return Vec3(p.x(), p.y(), -p.z()); }
Vec3 mirrorRotationVector(const Vec3& r) { return Vec3(-r.x(), -r.y(), r.z()); }
Vec3 mirrorPinAxis(const Vec3& a) { return Vec3(-a.x(), -a.y(), a.z()); }

Mat3 mirrorInertia(const Mat3& I) {
  Mat3 M = I;
  M(0, 2) = -I(0, 2);
  M(2, 0) = -I(2, 0);
  M(1, 2) = -I(1, 2);
  M(2, 1) = -I(2, 1);
  return M;
}

FramePose mirrorFramePose(const FramePose& X) {
  FramePose Y;
  Y.position_m = mirrorPoint(X.position_m);
  Y.rotation_rad = mirrorRotationVector(X.rotation_rad);
  return Y;
}

CoordinateRange mirrorRange(const CoordinateRange& r) {
  CoordinateRange m = r;
  if (r.coordinate == "rx" || r.coordinate == "ry" || r.coordinate == "pz") {
    m.min = -r.max;
    m.max = -r.min;
  }
  return m;
}

bool hasSuffix(const std::string& name, const std::string& suffix) {
  return !suffix.empty() && name.size() > suffix.size() &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string mirrorName(const std::string& name, const MirrorNames& n) {
  if (hasSuffix(name, n.from)) return name.substr(0, name.size() - n.from.size()) + n.to;
  if (hasSuffix(name, n.to)) return name.substr(0, name.size() - n.to.size()) + n.from;
  return name;
}

std::string mirrorMarkerName(const std::string& name, const MirrorNames& n) {
  auto starts = [&](const std::string& p) {
    return !p.empty() && name.size() > p.size() && name.compare(0, p.size(), p) == 0;
  };
  if (starts(n.marker_from)) return n.marker_to + name.substr(n.marker_from.size());
  if (starts(n.marker_to)) return n.marker_from + name.substr(n.marker_to.size());
  return name;
}

Body mirrorBody(const Body& b, const MirrorNames& n) {
  Body m = b;
  m.name = mirrorName(b.name, n);
  m.com_B_m = mirrorPoint(b.com_B_m);
  m.inertia_com_B_kgm2 = mirrorInertia(b.inertia_com_B_kgm2);
  for (std::string& bone : m.bones) bone = mirrorName(bone, n);
  m.region = mirrorName(b.region, n);
  for (Geometry& g : m.geometry) g.pose = mirrorFramePose(g.pose);
  return m;
}

Joint mirrorJoint(const Joint& j, const MirrorNames& n) {
  Joint m = j;
  m.name = mirrorName(j.name, n);
  m.parent = mirrorName(j.parent, n);
  m.child = mirrorName(j.child, n);
  m.parent_frame = mirrorFramePose(j.parent_frame);
  m.child_frame = mirrorFramePose(j.child_frame);
  if (j.type == JointType::Pin) m.axis = mirrorPinAxis(j.axis);
  m.default_rotation_rad = mirrorRotationVector(j.default_rotation_rad);
  m.default_position_m = mirrorPoint(j.default_position_m);
  for (CoordinateRange& r : m.ranges) r = mirrorRange(r);
  // Custom joints: the rotation axes mirror as a pin's axis and the translation axes as
  // points, so every function value (angle, distance) and every coordinate range stays.
  for (JointCoordinate& c : m.coordinates) c.name = mirrorName(c.name, n);
  for (TransformAxis& t : m.rotations) {
    t.axis = mirrorPinAxis(t.axis);
    t.coordinate = mirrorName(t.coordinate, n);
  }
  for (TransformAxis& t : m.translations) {
    t.axis = mirrorPoint(t.axis);
    t.coordinate = mirrorName(t.coordinate, n);
  }
  return m;
}

VirtualLink mirrorVirtualLink(const VirtualLink& v, const MirrorNames& n) {
  VirtualLink m = v;
  m.name = mirrorName(v.name, n);
  m.parent = mirrorName(v.parent, n);
  m.default_pose = mirrorFramePose(v.default_pose);
  return m;
}

static AttachmentPoint mirrorAttachment(const AttachmentPoint& p, const MirrorNames& n) {
  return AttachmentPoint{mirrorName(p.body, n), mirrorPoint(p.position_m)};
}

Wire mirrorWire(const Wire& w, const MirrorNames& n) {
  Wire m = w;
  m.name = mirrorName(w.name, n);
  m.muscle = mirrorName(w.muscle, n);
  for (AttachmentPoint& p : m.points) p = mirrorAttachment(p, n);
  return m;
}

Cartilage mirrorCartilage(const Cartilage& c, const MirrorNames& n) {
  Cartilage m = c;
  m.name = mirrorName(c.name, n);
  m.a = mirrorAttachment(c.a, n);
  m.b = mirrorAttachment(c.b, n);
  return m;
}

Marker mirrorMarker(const Marker& k, const MirrorNames& n) {
  Marker m = k;
  m.name = mirrorMarkerName(k.name, n);
  m.body = mirrorName(k.body, n);
  m.position_m = mirrorPoint(k.position_m);
  return m;
}

ContactPoint mirrorContactPoint(const ContactPoint& p, const MirrorNames& n) {
  ContactPoint m = p;
  m.name = mirrorName(p.name, n);
  m.body = mirrorName(p.body, n);
  m.position_m = mirrorPoint(p.position_m);
  return m;
}

JointLimit mirrorLimit(const JointLimit& l, const MirrorNames& n) {
  int axes[3];
  if (!parseAngleSequence(l.sequence, axes, nullptr)) {  // validate() reports it at l.where
    JointLimit m = l;
    m.joint = mirrorName(l.joint, n);
    return m;
  }
  return mirrorJointLimit(l, mirrorName(l.joint, n));
}

Model mirrorModel(const Model& model, const MirrorNames& n) {
  Model m = model;
  m.gravity_m_per_s2 = mirrorPoint(model.gravity_m_per_s2);
  for (Body& b : m.bodies) b = mirrorBody(b, n);
  for (Joint& j : m.joints) j = mirrorJoint(j, n);
  for (VirtualLink& v : m.virtual_links) v = mirrorVirtualLink(v, n);
  for (Wire& w : m.wires) w = mirrorWire(w, n);
  for (Cartilage& c : m.cartilages) c = mirrorCartilage(c, n);
  for (Marker& k : m.markers) k = mirrorMarker(k, n);
  for (FixedBody& f : m.fixed_bodies) f.body = mirrorName(f.body, n);
  for (JointLimit& l : m.joint_limits) l = mirrorLimit(l, n);
  for (ContactPoint& p : m.contact_points) p = mirrorContactPoint(p, n);
  return m;
}

namespace {

// Keeps the elements not on the `to` side, then appends mirrored copies of the `from` side.
template <class T, class IsTo, class IsFrom, class Mirror>
void regenerate(std::vector<T>& list, IsTo is_to, IsFrom is_from, Mirror mirror) {
  std::vector<T> kept, copies;
  for (const T& e : list) {
    if (is_to(e)) continue;
    kept.push_back(e);
    if (is_from(e)) copies.push_back(mirror(e));
  }
  kept.insert(kept.end(), copies.begin(), copies.end());
  list.swap(kept);
}

}  // namespace

Model mirrorSide(const Model& model, const MirrorNames& n) {
  Model m = model;
  auto to = [&](const std::string& s) { return hasSuffix(s, n.to); };
  auto from = [&](const std::string& s) { return hasSuffix(s, n.from); };
  regenerate(
      m.bodies, [&](const Body& e) { return to(e.name); },
      [&](const Body& e) { return from(e.name); }, [&](const Body& e) { return mirrorBody(e, n); });
  regenerate(
      m.joints, [&](const Joint& e) { return to(e.name); },
      [&](const Joint& e) { return from(e.name); },
      [&](const Joint& e) { return mirrorJoint(e, n); });
  regenerate(
      m.virtual_links, [&](const VirtualLink& e) { return to(e.name); },
      [&](const VirtualLink& e) { return from(e.name); },
      [&](const VirtualLink& e) { return mirrorVirtualLink(e, n); });
  regenerate(
      m.wires, [&](const Wire& e) { return to(e.name); },
      [&](const Wire& e) { return from(e.name); }, [&](const Wire& e) { return mirrorWire(e, n); });
  regenerate(
      m.cartilages, [&](const Cartilage& e) { return to(e.name); },
      [&](const Cartilage& e) { return from(e.name); },
      [&](const Cartilage& e) { return mirrorCartilage(e, n); });
  regenerate(
      m.markers, [&](const Marker& e) { return to(e.body); },
      [&](const Marker& e) { return from(e.body); },
      [&](const Marker& e) { return mirrorMarker(e, n); });
  // A limit whose sequence is not valid has no defined mirror image: no copy is made (the
  // original stays, and validate() reports it at its `where`).
  int axes[3];
  regenerate(
      m.joint_limits, [&](const JointLimit& e) { return to(e.joint); },
      [&](const JointLimit& e) {
        return from(e.joint) && parseAngleSequence(e.sequence, axes, nullptr);
      },
      [&](const JointLimit& e) { return mirrorLimit(e, n); });
  regenerate(
      m.contact_points, [&](const ContactPoint& e) { return to(e.body); },
      [&](const ContactPoint& e) { return from(e.body); },
      [&](const ContactPoint& e) { return mirrorContactPoint(e, n); });
  return m;
}

}  // namespace somato
