// Scaling a model to a subject (see scale.h).
#include <somato/core/model/scale.h>

#include <somato/core/model/diagnostics.h>
#include <somato/core/model/musculotendon.h>
#include <somato/core/model/topology.h>
#include <somato/core/motion/retarget.h>  // linkPoses: forward kinematics of the link frames

#include <algorithm>
#include <cmath>

namespace somato {

namespace {

// Scaling matrix of every body and virtual link in its own frame (scale.h), by name.
class LinkScaling {
 public:
  LinkScaling(const Model& model, const ScaleFactors& factors) : model_(model) {
    std::vector<Diagnostic> problems;
    for (const auto& [name, s] : factors) {
      if (model.findBody(name) < 0)
        problems.push_back({"", 0, "scale factor", name, "unknown body '" + name + "'"});
      else if (!s.allFinite() || !(s.array() > 0).all())
        problems.push_back(
            {"", 0, "scale factor", name, "scale factors must be finite and > 0 (x, y, z)"});
    }
    if (!problems.empty()) throw InputError(problems);
    for (const Body& b : model.bodies) {
      const auto it = factors.find(b.name);
      S_[b.name] = it == factors.end() ? Mat3::Identity() : Mat3(it->second.asDiagonal());
    }
    for (const VirtualLink& v : model.virtual_links) resolve(v.name, 0);
  }

  /// S of a body or virtual link; identity for ground.
  const Mat3& of(const std::string& link) const {
    static const Mat3 kIdentity = Mat3::Identity();
    const auto it = S_.find(link);
    return it == S_.end() ? kIdentity : it->second;
  }
  Vec3 point(const std::string& link, const Vec3& p) const { return of(link) * p; }

 private:
  const Mat3& resolve(const std::string& name, size_t depth) {
    const auto it = S_.find(name);
    if (it != S_.end()) return it->second;
    const int v = model_.findVirtualLink(name);
    if (v < 0 || depth > model_.virtual_links.size()) return S_[name] = Mat3::Identity();  // ground
    const VirtualLink& link = model_.virtual_links[v];
    const Mat3 S_P = resolve(link.parent, depth + 1);
    const Mat3 R_PV = rotationFromVector(link.default_pose.rotation_rad);
    return S_[name] = R_PV.transpose() * S_P * R_PV;
  }

  const Model& model_;
  std::map<std::string, Mat3> S_;
};

// Length of the shape frame's axes under S (in the body frame), for display geometry.
void scaleGeometry(Geometry& g, const Mat3& S_B) {
  const Mat3 R = rotationFromVector(g.pose.rotation_rad);
  const Mat3 S_G = R.transpose() * S_B * R;
  const Vec3 axis(S_G.col(0).norm(), S_G.col(1).norm(), S_G.col(2).norm());
  g.pose.position_m = S_B * g.pose.position_m;
  switch (g.shape) {
    case Geometry::Shape::Sphere:
      g.size_m[0] *= axis.mean();
      break;
    case Geometry::Shape::Capsule:
    case Geometry::Shape::Cylinder:
      g.size_m[0] *= 0.5 * (axis[0] + axis[2]);
      g.size_m[1] *= axis[1];
      break;
    case Geometry::Shape::Box:
    case Geometry::Shape::Ellipsoid:
      g.size_m = g.size_m.cwiseProduct(axis);
      break;
  }
}

}  // namespace

double totalMass(const Model& model) {
  double m = 0;
  for (const Body& b : model.bodies) m += b.mass_kg;
  return m;
}

Mat3 scaleInertia(const Mat3& I, const Vec3& s, double mass_ratio) {
  const Mat3 C = 0.5 * I.trace() * Mat3::Identity() - I;
  const Mat3 S = s.asDiagonal();
  Mat3 C2 = mass_ratio * S * C * S;
  C2 = 0.5 * (C2 + C2.transpose());
  return C2.trace() * Mat3::Identity() - C2;
}

std::vector<double> defaultPathLengths(const Model& model) {
  const Topology topo = buildTopology(model);
  std::vector<Mat3> R_GL;
  std::vector<Vec3> p_GL;
  linkPoses(topo, defaultCoordinates(model, topo), R_GL, p_GL);
  auto ground = [&](const AttachmentPoint& a) -> Vec3 {
    const int link = topo.findLink(a.body);
    return link < 0 ? a.position_m : Vec3(p_GL[link] + R_GL[link] * a.position_m);
  };
  std::vector<double> lengths;
  lengths.reserve(model.wires.size() + model.cartilages.size());
  for (const Wire& w : model.wires) {
    double l = 0;
    for (size_t k = 0; k + 1 < w.points.size(); ++k)
      l += (ground(w.points[k + 1]) - ground(w.points[k])).norm();
    lengths.push_back(l);
  }
  for (const Cartilage& c : model.cartilages) lengths.push_back((ground(c.b) - ground(c.a)).norm());
  return lengths;
}

Model scaleModel(const Model& model, const ScaleFactors& body_factors,
                 const ScaleOptions& options) {
  const LinkScaling S(model, body_factors);
  const double mass0 = totalMass(model);
  double k = 1;
  if (options.mass_kg) {
    if (!std::isfinite(*options.mass_kg) || !(*options.mass_kg > 0))
      throw InputError({{"", 0, "mass", "", "the subject mass must be finite and > 0 kg"}});
    k = *options.mass_kg / mass0;
  }
  Model out = model;
  if (!options.name.empty()) out.name = options.name;
  for (Body& b : out.bodies) {
    const auto it = body_factors.find(b.name);
    const Vec3 s = it == body_factors.end() ? Vec3::Ones() : it->second;
    b.mass_kg *= k;
    b.com_B_m = b.com_B_m.cwiseProduct(s);
    b.inertia_com_B_kgm2 = scaleInertia(b.inertia_com_B_kgm2, s, k);
    for (Geometry& g : b.geometry) scaleGeometry(g, S.of(b.name));
  }
  for (Joint& j : out.joints) {
    const Mat3& S_P = S.of(j.parent);
    j.parent_frame.position_m = S_P * j.parent_frame.position_m;
    j.child_frame.position_m = S.point(j.child, j.child_frame.position_m);
    if (j.type == JointType::Free && j.parent != "ground") {
      const Mat3 R_PF = rotationFromVector(j.parent_frame.rotation_rad);
      j.default_position_m = R_PF.transpose() * S_P * R_PF * j.default_position_m;
    }
  }
  for (VirtualLink& v : out.virtual_links)
    v.default_pose.position_m = S.point(v.parent, v.default_pose.position_m);
  for (Wire& w : out.wires)
    for (AttachmentPoint& p : w.points) p.position_m = S.point(p.body, p.position_m);
  for (Cartilage& c : out.cartilages) {
    c.a.position_m = S.point(c.a.body, c.a.position_m);
    c.b.position_m = S.point(c.b.body, c.b.position_m);
  }
  for (Marker& m : out.markers) m.position_m = S.point(m.body, m.position_m);
  for (ContactPoint& c : out.contact_points) c.position_m = S.point(c.body, c.position_m);

  // Slack and rest lengths keep their ratio to the default-pose path length.
  const bool any_length =
      std::any_of(model.wires.begin(), model.wires.end(),
                  [](const Wire& w) { return w.slack_length_m.has_value(); }) ||
      std::any_of(model.cartilages.begin(), model.cartilages.end(),
                  [](const Cartilage& c) { return c.rest_length_m.has_value(); }) ||
      std::any_of(model.wires.begin(), model.wires.end(), [](const Wire& w) {
        return w.optimal_fiber_length_m.has_value() || w.tendon_slack_length_m.has_value();
      });
  if (any_length) {
    const std::vector<double> before = defaultPathLengths(model), after = defaultPathLengths(out);
    auto ratio = [&](size_t i) { return before[i] > 0 ? after[i] / before[i] : 1.0; };
    for (size_t i = 0; i < out.wires.size(); ++i)
      if (out.wires[i].slack_length_m) *out.wires[i].slack_length_m *= ratio(i);
    for (size_t i = 0; i < out.cartilages.size(); ++i)
      if (out.cartilages[i].rest_length_m)
        *out.cartilages[i].rest_length_m *= ratio(out.wires.size() + i);
    // Hill-type fibre and tendon lengths: the musculotendon unit's ratio (muscle + its tendons)
    for (const MusculotendonUnit& u : musculotendonUnits(out)) {
      Wire& w = out.wires[u.muscle];
      if (!(w.optimal_fiber_length_m || w.tendon_slack_length_m)) continue;
      double b = 0, a = 0;
      for (int t : u.wires) {
        b += before[t];
        a += after[t];
      }
      const double r = b > 0 ? a / b : 1.0;
      if (w.optimal_fiber_length_m) *w.optimal_fiber_length_m *= r;
      if (w.tendon_slack_length_m) *w.tendon_slack_length_m *= r;
    }
  }
  if (options.scale_max_force) {
    const double f = std::pow(k, 2.0 / 3.0);
    for (Wire& w : out.wires)
      if (w.max_isometric_force_N) *w.max_isometric_force_N *= f;
  }
  return out;
}

}  // namespace somato
