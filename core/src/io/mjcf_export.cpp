// MJCF export (see mjcf_export.h and docs/mjcf-export.md).
//
// Each link becomes a <body> whose frame is the link's child joint frame M, nested under its
// parent link's body; the body's pos/quat are the zero-pose transform X_{M_parent,F}:
//     X_{Mp,F} = inverse(X_{Bp,Mp}) * X_{Bp,F}
// (Bp: parent body frame; for ground and virtual links the body frame is M itself).
// MuJoCo's joints then sit at the body origin, which is M's origin, with axes in F's axes at
// the zero pose, so:
//   pin   -> hinge about the model's axis (in F = in M), qpos = angle;
//   ball  -> ball, qpos = quaternion of R_FM;
//   weld  -> no joint;
//   free  -> under the world body: type="free" (qpos = pose of M in the world);
//            nested (MuJoCo rejects nested free joints, "free joint can only be used on top
//            level"): three slides along the body's x, y, z (= F's axes) then a ball, so that
//            qpos = (p_FM in F, quaternion of R_FM).
#include <somato/core/io/mjcf_export.h>
#include <somato/core/io/text.h>
#include <somato/core/model/topology.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace somato {

namespace {

struct Pose {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  Pose operator*(const Pose& o) const { return {R * o.R, p + R * o.p}; }
  Pose inverse() const { return {R.transpose(), -(R.transpose() * p)}; }
  Vec3 apply(const Vec3& q) const { return p + R * q; }
};

Pose toPose(const FramePose& f) { return {rotationFromVector(f.rotation_rad), f.position_m}; }

std::string num(double v) {
  return v == 0 ? "0" : text::roundTripNumber(v);  // "0" also for -0
}

std::string vec(const Vec3& v) { return num(v.x()) + " " + num(v.y()) + " " + num(v.z()); }

/// MuJoCo quaternion "w x y z", w >= 0.
std::string quat(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return num(q.w()) + " " + num(q.x()) + " " + num(q.y()) + " " + num(q.z());
}

bool isIdentity(const Mat3& R) { return (R - Mat3::Identity()).cwiseAbs().maxCoeff() == 0; }

std::string attr(const char* name, const std::string& value) {
  return std::string(" ") + name + "=\"" + text::xmlEscape(value) + "\"";
}

/// pos/quat attributes of a frame (omitted when zero/identity).
std::string poseAttrs(const Pose& X) {
  std::string s;
  if (X.p.cwiseAbs().maxCoeff() != 0) s += attr("pos", vec(X.p));
  if (!isIdentity(X.R)) s += attr("quat", quat(X.R));
  return s;
}

std::string siteName(const std::string& path, int k) { return path + "_p" + std::to_string(k); }

class Exporter {
 public:
  Exporter(const Model& m, const MjcfOptions& o) : model_(m), opt_(o), topo_(buildTopology(m)) {
    const int n = static_cast<int>(topo_.links.size());
    children_.resize(n);
    roots_.clear();
    for (int k = 0; k < n; ++k) {
      const int p = topo_.links[k].parent;
      (p < 0 ? roots_ : children_[p]).push_back(k);
    }
    // Sites per link (-1 = ground), in model order: wires then cartilages.
    sites_.resize(n + 1);
    auto addSite = [&](const std::string& path, int k, const AttachmentPoint& a) {
      const int link = topo_.findLink(a.body);
      if (link == -2)
        throw std::invalid_argument("exportMjcf: path '" + path + "': unknown body '" + a.body +
                                    "'");
      sites_[link + 1].push_back({siteName(path, k), a.position_m});
    };
    for (const Wire& w : model_.wires)
      for (size_t k = 0; k < w.points.size(); ++k)
        addSite(w.name, static_cast<int>(k), w.points[k]);
    for (const Cartilage& c : model_.cartilages) {
      addSite(c.name, 0, c.a);
      addSite(c.name, 1, c.b);
    }
  }

  std::string run() {
    std::ostringstream& o = out_;
    o << "<mujoco" << attr("model", model_.name.empty() ? "somato" : model_.name) << ">\n";
    o << "  <!-- Exported by somato (exportMjcf) for independent kinematic checks. Each body's\n"
         "       frame is its link's child joint frame M; see docs/mjcf-export.md for the\n"
         "       qpos/qvel correspondence with somato's pose coordinates and speeds. -->\n";
    o << "  <compiler angle=\"radian\" inertiafromgeom=\"false\" fusestatic=\"false\"/>\n";
    o << "  <option" << attr("gravity", vec(model_.gravity_m_per_s2)) << "/>\n";
    o << "  <worldbody>\n";
    writeSites(-1, Pose{}, 2);
    for (int k : roots_) writeBody(k, 2);
    o << "  </worldbody>\n";
    writeTendons();
    writeKeyframe();
    o << "</mujoco>\n";
    return o.str();
  }

 private:
  struct Site {
    std::string name;
    Vec3 p_B;
  };

  static std::string indent(int n) { return std::string(2 * n, ' '); }

  /// X_{B,M} of a link: its child joint frame in its body frame (identity for virtual links).
  Pose X_BM(int k) const { return k < 0 ? Pose{} : toPose(topo_.links[k].X_LM); }

  void writeSites(int link, const Pose& X_MB, int level) {
    for (const Site& s : sites_[link + 1])
      out_ << indent(level) << "<site" << attr("name", s.name)
           << attr("pos", vec(X_MB.apply(s.p_B))) << " size=\"0.002\"/>\n";
  }

  void writeBody(int k, int level) {
    const Link& L = topo_.links[k];
    const Pose X_PF = toPose(L.X_PF);  // F in the parent's body frame
    Pose X_MpF = X_BM(L.parent).inverse() * X_PF;
    const Pose X_MB = X_BM(k).inverse();
    std::vector<int> hinges;  // custom joints: rotation axes that are hinges, in order
    if (L.type == JointType::Custom) X_MpF = X_MpF * customHinges(k, hinges);
    const bool top = L.parent < 0;
    std::ostringstream& o = out_;
    o << indent(level) << "<body" << attr("name", L.name) << poseAttrs(X_MpF) << ">\n";
    const std::string in = indent(level + 1);
    // Joints.
    switch (L.type) {
      case JointType::Free:
        if (top) {
          o << in << "<joint" << attr("name", L.joint_name) << " type=\"free\"/>\n";
          qpos_.push_back({L.joint_name, k, QposKind::TopFree});
        } else {
          const char* axes[] = {"1 0 0", "0 1 0", "0 0 1"};
          const char* suffix[] = {"_tx", "_ty", "_tz"};
          for (int a = 0; a < 3; ++a)
            o << in << "<joint" << attr("name", L.joint_name + suffix[a])
              << " type=\"slide\" axis=\"" << axes[a] << "\"/>\n";
          o << in << "<joint" << attr("name", L.joint_name) << " type=\"ball\"/>\n";
          qpos_.push_back({L.joint_name, k, QposKind::NestedFree});
        }
        break;
      case JointType::Ball:
        o << in << "<joint" << attr("name", L.joint_name) << " type=\"ball\"/>\n";
        qpos_.push_back({L.joint_name, k, QposKind::Ball});
        break;
      case JointType::Pin:
        o << in << "<joint" << attr("name", L.joint_name) << " type=\"hinge\""
          << attr("axis", vec(L.pin_axis_F)) << "/>\n";
        qpos_.push_back({L.joint_name, k, QposKind::Hinge});
        break;
      case JointType::Weld:
        break;
      case JointType::Custom: {
        const Joint& J = model_.joints[L.joint];
        for (int a : hinges) {
          const JointCoordinate& c = J.coordinates[customCoordinate(J, a)];
          o << in << "<joint" << attr("name", c.name) << " type=\"hinge\""
            << attr("axis", vec(J.rotations[a].axis.normalized())) << "/>\n";
          qpos_.push_back({c.name, k, QposKind::CustomHinge, customCoordinate(J, a)});
        }
        break;
      }
    }
    // Inertia, in the M frame.
    if (L.is_virtual) {
      const double m = opt_.virtual_link_mass_kg;
      const double I = m * 0.01 * 0.01;  // as a 1 cm radius of gyration
      o << in << "<inertial pos=\"0 0 0\"" << attr("mass", num(m))
        << attr("diaginertia", vec(Vec3::Constant(I))) << "/>\n";
    } else {
      const Body& b = model_.bodies[L.element];
      const Vec3 com = X_MB.apply(b.com_B_m);
      Mat3 I = X_MB.R * b.inertia_com_B_kgm2 * X_MB.R.transpose();
      I = (0.5 * (I + I.transpose())).eval();
      o << in << "<inertial" << attr("pos", vec(com)) << attr("mass", num(b.mass_kg))
        << attr("fullinertia", num(I(0, 0)) + " " + num(I(1, 1)) + " " + num(I(2, 2)) + " " +
                                   num(I(0, 1)) + " " + num(I(0, 2)) + " " + num(I(1, 2)))
        << "/>\n";
      if (opt_.include_geometry)
        for (const Geometry& g : b.geometry) writeGeom(g, X_MB, level + 1);
    }
    writeSites(k, X_MB, level + 1);
    for (int c : children_[k]) writeBody(c, level + 1);
    o << indent(level) << "</body>\n";
  }

  void writeGeom(const Geometry& g, const Pose& X_MB, int level) {
    Pose X = X_MB * toPose(g.pose);
    const Vec3& s = g.size_m;
    std::string type, size;
    switch (g.shape) {
      case Geometry::Shape::Sphere:
        type = "sphere";
        size = num(s.x());
        break;
      case Geometry::Shape::Capsule:
      case Geometry::Shape::Cylinder:
        // somato: along local Y; MuJoCo: along local Z. Rotate -90 deg about X (Z -> Y).
        type = g.shape == Geometry::Shape::Capsule ? "capsule" : "cylinder";
        size = num(s.x()) + " " + num(s.y());
        X = X * Pose{Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitX()).toRotationMatrix(), Vec3::Zero()};
        break;
      case Geometry::Shape::Box:
        type = "box";
        size = vec(s);
        break;
      case Geometry::Shape::Ellipsoid:
        type = "ellipsoid";
        size = vec(s);
        break;
    }
    out_ << indent(level) << "<geom" << attr("type", type) << attr("size", size) << poseAttrs(X)
         << " contype=\"0\" conaffinity=\"0\" group=\"1\"/>\n";
  }

  void writeTendons() {
    if (model_.wires.empty() && model_.cartilages.empty()) return;
    std::ostringstream& o = out_;
    o << "  <tendon>\n";
    auto spatial = [&](const std::string& name, int npoints) {
      o << "    <spatial" << attr("name", name) << ">\n";
      for (int k = 0; k < npoints; ++k)
        o << "      <site" << attr("site", siteName(name, k)) << "/>\n";
      o << "    </spatial>\n";
    };
    for (const Wire& w : model_.wires) spatial(w.name, static_cast<int>(w.points.size()));
    for (const Cartilage& c : model_.cartilages) spatial(c.name, 2);
    o << "  </tendon>\n";
  }

  /// The model's default pose as a keyframe "default" (qpos in MuJoCo's joint order, which is
  /// the depth-first order the bodies are written in).
  void writeKeyframe() {
    if (qpos_.empty()) return;
    const Eigen::VectorXd c = defaultCoordinates(model_, topo_);
    std::string q;
    auto add = [&](const std::string& s) { q += (q.empty() ? "" : " ") + s; };
    for (const Qpos& e : qpos_) {
      const Link& L = topo_.links[e.link];
      const int o = L.coord_offset;
      switch (e.kind) {
        case QposKind::TopFree: {
          const Pose X_GF = toPose(L.X_PF);
          const Pose X_FM{rotationFromVector(c.segment<3>(o)), c.segment<3>(o + 3)};
          const Pose X_GM = X_GF * X_FM;
          add(vec(X_GM.p));
          add(quat(X_GM.R));
          break;
        }
        case QposKind::NestedFree:
          add(vec(c.segment<3>(o + 3)));
          add(quat(rotationFromVector(c.segment<3>(o))));
          break;
        case QposKind::Ball:
          add(quat(rotationFromVector(c.segment<3>(o))));
          break;
        case QposKind::Hinge:
          add(num(c[o]));
          break;
        case QposKind::CustomHinge:
          add(num(c[o + e.coordinate]));
          break;
      }
    }
    out_ << "  <keyframe>\n    <key name=\"default\"" << attr("qpos", q) << "/>\n  </keyframe>\n";
  }

  enum class QposKind { TopFree, NestedFree, Ball, Hinge, CustomHinge };
  struct Qpos {
    std::string joint;
    int link;
    QposKind kind;
    int coordinate = 0;  ///< CustomHinge: index into the joint's coordinates
  };

  /// Index of the coordinate of rotation axis a of a custom joint, -1 if none.
  static int customCoordinate(const Joint& J, int a) {
    for (size_t i = 0; i < J.coordinates.size(); ++i)
      if (J.coordinates[i].name == J.rotations[a].coordinate) return static_cast<int>(i);
    return -1;
  }

  /// A custom joint MuJoCo can express: each rotation the identity function of its own
  /// coordinate (a hinge, written in rotation order: MuJoCo composes a body's joints as the
  /// body-fixed sequence) or a constant 0, each translation a constant (the returned offset of
  /// the body, in F). Throws std::invalid_argument naming the joint otherwise.
  Pose customHinges(int k, std::vector<int>& hinges) const {
    const Joint& J = model_.joints[topo_.links[k].joint];
    auto fail = [&](const std::string& what) {
      throw std::invalid_argument("exportMjcf: joint '" + J.name + "': " + what +
                                  "; MJCF export supports custom joints whose rotations are "
                                  "each the identity of one coordinate (hinges) or 0 and whose "
                                  "translations are constant");
    };
    std::vector<int> uses(J.coordinates.size(), 0);
    for (int a = 0; a < 3; ++a) {
      const ScalarFunction& f = J.rotations[a].function;
      const int c = customCoordinate(J, a);
      if (f.isConstant() && f.value(0) == 0) continue;
      const bool identity = f.kind() == ScalarFunction::Kind::Linear && f.inner() == nullptr &&
                            f.scale() == 1 && f.coefficients()[0] == 1 && f.coefficients()[1] == 0;
      if (c < 0 || !identity)
        fail("rotation " + std::to_string(a + 1) + " is " + f.describe() +
             (c < 0 ? " of no coordinate" : ""));
      ++uses[c];
      hinges.push_back(a);
    }
    Pose X;
    for (int a = 0; a < 3; ++a) {
      const TransformAxis& t = J.translations[a];
      if (!t.function.isConstant())
        fail("translation " + std::to_string(a + 1) + " is " + t.function.describe());
      X.p += t.function.value(0) * t.axis.normalized();
    }
    for (size_t i = 0; i < uses.size(); ++i)
      if (uses[i] != 1)
        fail("coordinate '" + J.coordinates[i].name + "' drives " + std::to_string(uses[i]) +
             " rotations");
    return X;
  }

  const Model& model_;
  MjcfOptions opt_;
  Topology topo_;
  std::vector<std::vector<int>> children_;
  std::vector<int> roots_;
  std::vector<std::vector<Site>> sites_;
  std::vector<Qpos> qpos_;
  std::ostringstream out_;
};

}  // namespace

std::string exportMjcf(const Model& model, const MjcfOptions& options) {
  return Exporter(model, options).run();
}

}  // namespace somato
