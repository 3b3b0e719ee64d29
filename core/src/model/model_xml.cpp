// Reading, validating and writing model files; the format is docs/model-format.md.
//
// Two layers:
//  * the parser checks what only the XML can show (syntax, unknown elements and attributes,
//    numbers that do not parse, vectors of the wrong length, enumerations, duplicated
//    sub-elements) and builds a Model;
//  * validate() checks the consistency rules on any Model, using each element's `where`.
// parseModel() runs both and throws one InputError with every problem, sorted by line.
// When a value cannot be read the parser stores a harmless placeholder so that validate()
// does not report the same problem a second time.
#include "io/xml_error.h"
#include <somato/core/io/files.h>
#include <somato/core/io/text.h>
#include <somato/core/model/joint_limit.h>
#include <somato/core/model/model_xml.h>
#include <tinyxml2.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <unordered_map>
#include <unordered_set>

namespace somato {

namespace {

using tinyxml2::XMLElement;
using tinyxml2::XMLNode;

constexpr const char* kGround = "ground";

// Kinds that may carry <defaults>, in the order of `ParseHints::defaults`.
constexpr const char* kDefaultKinds[] = {"muscle", "tendon", "ligament", "cartilage"};
constexpr int kCartilageDefaults = 3;

KindDefaults& defaultsOf(Model& model, int kind) {
  switch (kind) {
    case 0:
      return model.muscle_defaults;
    case 1:
      return model.tendon_defaults;
    case 2:
      return model.ligament_defaults;
    default:
      return model.cartilage_defaults;
  }
}
const KindDefaults& defaultsOf(const Model& model, int kind) {
  switch (kind) {
    case 0:
      return model.muscle_defaults;
    case 1:
      return model.tendon_defaults;
    case 2:
      return model.ligament_defaults;
    default:
      return model.cartilage_defaults;
  }
}

// ---------------------------------------------------------------------------------------
// Small text helpers (locale-independent).

using text::exactNumber;
using text::shortestNumber;

std::string exactVector(const Vec3& v) {
  return exactNumber(v.x()) + ' ' + exactNumber(v.y()) + ' ' + exactNumber(v.z());
}

std::string shortVector(const Vec3& v) {
  return shortestNumber(v.x()) + ' ' + shortestNumber(v.y()) + ' ' + shortestNumber(v.z());
}

// XML white space (space, tab, line feed, carriage return).
constexpr std::string_view kXmlSpace = " \t\n\r";

// Parses one whole token as a finite double. On failure returns false and says why.
bool parseNumber(std::string_view token, double* value, std::string* why) {
  const char* first = token.data();
  const char* last = token.data() + token.size();
  if (first != last && *first == '+') ++first;  // from_chars does not take a leading '+'
  double parsed = 0;
  const auto result = std::from_chars(first, last, parsed, std::chars_format::general);
  if (result.ec == std::errc::result_out_of_range) {
    *why = "'" + std::string(token) + "' is out of range";
    return false;
  }
  if (result.ec != std::errc() || result.ptr != last || first == last) {
    *why = "'" + std::string(token) + "' is not a number";
    return false;
  }
  if (!std::isfinite(parsed)) {
    *why = "'" + std::string(token) + "' is not a finite number";
    return false;
  }
  *value = parsed;
  return true;
}

std::string joinWords(const std::vector<std::string>& words) {
  std::string text;
  for (const std::string& w : words) text += (text.empty() ? "" : " ") + w;
  return text;
}

// Pose coordinates of each joint type (the names used by pose files and <range>).
std::vector<std::string> coordinatesOf(JointType type) {
  switch (type) {
    case JointType::Free:
      return {"rx", "ry", "rz", "px", "py", "pz"};
    case JointType::Ball:
      return {"rx", "ry", "rz"};
    case JointType::Pin:
      return {"angle"};
    case JointType::Weld:
    case JointType::Custom:  // named by its <coordinate> elements
      return {};
  }
  return {};
}

// Number of meaningful size entries of a geometry shape.
int sizeCountOf(Geometry::Shape shape) {
  switch (shape) {
    case Geometry::Shape::Sphere:
      return 1;
    case Geometry::Shape::Capsule:
    case Geometry::Shape::Cylinder:
      return 2;
    case Geometry::Shape::Box:
    case Geometry::Shape::Ellipsoid:
      return 3;
  }
  return 3;
}

bool parseJointType(const std::string& s, JointType* type) {
  for (JointType t :
       {JointType::Free, JointType::Ball, JointType::Pin, JointType::Weld, JointType::Custom})
    if (s == toString(t)) return *type = t, true;
  return false;
}

bool parseWireKind(const std::string& s, WireKind* kind) {
  for (WireKind k : {WireKind::Muscle, WireKind::Tendon, WireKind::Ligament})
    if (s == toString(k)) return *kind = k, true;
  return false;
}

bool parseWrapShape(const std::string& s, WrapSurface::Shape* shape) {
  using S = WrapSurface::Shape;
  for (S k : {S::Cylinder, S::Sphere, S::Ellipsoid, S::Torus})
    if (s == toString(k)) return *shape = k, true;
  return false;
}

// Number of meaningful dimensions of a wrap surface shape (WrapSurface::dimensions_m).
int dimensionCountOf(WrapSurface::Shape shape) {
  switch (shape) {
    case WrapSurface::Shape::Sphere:
      return 1;
    case WrapSurface::Shape::Cylinder:
    case WrapSurface::Shape::Torus:
      return 2;
    case WrapSurface::Shape::Ellipsoid:
      return 3;
  }
  return 3;
}

const std::vector<std::string>& wrapQuadrants() {
  static const std::vector<std::string> q = {"all", "+x", "-x", "+y", "-y", "+z", "-z"};
  return q;
}

const std::vector<std::string>& functionTags() {
  static const std::vector<std::string> tags = {"constant",         "linear",
                                                "polynomial",       "piecewise_linear",
                                                "natural_cubic_spline", "simm_spline"};
  return tags;
}

bool parseShape(const std::string& s, Geometry::Shape* shape) {
  using S = Geometry::Shape;
  for (S k : {S::Sphere, S::Capsule, S::Cylinder, S::Box, S::Ellipsoid})
    if (s == toString(k)) return *shape = k, true;
  return false;
}

// ---------------------------------------------------------------------------------------
// What the parser knows about elements the Model has no SourceLocation for.
struct ParseHints {
  SourceLocation root;
  SourceLocation defaults[4];              // per kDefaultKinds
  std::vector<int> cartilage_point_count;  // points the file gave each cartilage
};

// ---------------------------------------------------------------------------------------
// validate()

class Validator {
 public:
  Validator(const Model& model, const ParseHints* hints) : model_(model), hints_(hints) {}

  std::vector<Diagnostic> run() {
    checkModel();
    indexNames();
    checkBodies();
    checkJoints();
    checkTree();
    checkVirtualLinks();
    checkWires();
    checkCartilages();
    checkWrapSurfaces();
    checkMarkers();
    checkFixedBodies();
    checkJointLimits();
    checkContactPoints();
    return std::move(problems_);
  }

 private:
  void report(const SourceLocation& where, const char* element, const std::string& name,
              std::string message) {
    problems_.push_back(Diagnostic{where.file, where.line, element, name, std::move(message)});
  }

  SourceLocation rootWhere() const {
    return hints_ ? hints_->root : SourceLocation{model_.source_file, 0};
  }

  static std::string lineOf(const SourceLocation& where) {
    return where.line > 0 ? " at line " + std::to_string(where.line) : std::string();
  }

  void checkFinite(const Vec3& v, const SourceLocation& where, const char* element,
                   const std::string& name, const std::string& what) {
    if (!v.allFinite())
      report(where, element, name, what + " is not finite (" + shortVector(v) + ")");
  }

  // The value must be finite and > 0 (or >= 0 with allow_zero).
  void checkPositive(double value, const SourceLocation& where, const char* element,
                     const std::string& name, const std::string& what, bool allow_zero) {
    if (!std::isfinite(value))
      report(where, element, name, what + " is not finite (" + shortestNumber(value) + ")");
    else if (allow_zero ? value < 0 : value <= 0)
      report(where, element, name,
             what + (allow_zero ? " must be >= 0" : " must be > 0") + " (is " +
                 shortestNumber(value) + ")");
  }

  void checkModel() {
    const SourceLocation root = rootWhere();
    if (model_.format_version != Model::kFormatVersion)
      report(root, "somato_model", model_.name,
             "unsupported format version " + std::to_string(model_.format_version) +
                 " (this library reads version " + std::to_string(Model::kFormatVersion) + ")");
    if (model_.name.empty()) report(root, "somato_model", "", "the model has no name");
    checkFinite(model_.gravity_m_per_s2, root, "somato_model", model_.name, "gravity");
    for (int kind = 0; kind < 4; ++kind) {
      const KindDefaults& d = defaultsOf(model_, kind);
      const SourceLocation where =
          hints_ ? hints_->defaults[kind] : SourceLocation{model_.source_file, 0};
      const std::string prefix = std::string("kind '") + kDefaultKinds[kind] + "': ";
      if (d.stiffness_N_per_m)
        checkPositive(*d.stiffness_N_per_m, where, "defaults", "", prefix + "stiffness", false);
      if (d.damping_Ns_per_m)
        checkPositive(*d.damping_Ns_per_m, where, "defaults", "", prefix + "damping", true);
      if (d.failure_load_N)
        checkPositive(*d.failure_load_N, where, "defaults", "", prefix + "failure_load", false);
    }
  }

  // One namespace: reports empty names, 'ground' (if reserved) and duplicates.
  struct Entry {
    const char* element;
    SourceLocation where;
  };
  using Namespace = std::unordered_map<std::string, Entry>;

  void addName(Namespace* names, const std::string& name, const char* element,
               const SourceLocation& where) {
    if (name.empty()) return;  // reported once, by indexNames()
    const auto [it, inserted] = names->emplace(name, Entry{element, where});
    if (!inserted)
      report(where, element, name,
             "duplicate name '" + name + "' (also the name of the " + it->second.element +
                 lineOf(it->second.where) + ")");
  }

  void indexNames() {
    auto requireName = [&](const std::string& name, const SourceLocation& where,
                           const char* element, bool ground_reserved) {
      if (name.empty())
        report(where, element, "", "has no name");
      else if (ground_reserved && name == kGround)
        report(where, element, name, "'ground' is reserved for the fixed world frame");
    };
    for (const Body& b : model_.bodies) requireName(b.name, b.where, "body", true);
    for (const Joint& j : model_.joints) requireName(j.name, j.where, "joint", false);
    for (const VirtualLink& v : model_.virtual_links)
      requireName(v.name, v.where, "virtual_link", true);
    for (const Wire& w : model_.wires) requireName(w.name, w.where, "wire", false);
    for (const Cartilage& c : model_.cartilages) requireName(c.name, c.where, "cartilage", false);
    for (const Marker& m : model_.markers) requireName(m.name, m.where, "marker", false);
    for (const ContactPoint& p : model_.contact_points)
      requireName(p.name, p.where, "contact_point", false);

    // Links: bodies and virtual links.
    Namespace links;
    for (const Body& b : model_.bodies) addName(&links, b.name, "body", b.where);
    for (const VirtualLink& v : model_.virtual_links)
      addName(&links, v.name, "virtual_link", v.where);
    // Mobilizers: joints and the implicit joints of virtual links. Two virtual links with
    // one name were reported above already.
    Namespace mobilizers;
    for (const Joint& j : model_.joints) addName(&mobilizers, j.name, "joint", j.where);
    for (const VirtualLink& v : model_.virtual_links) {
      const auto it = mobilizers.find(v.name);
      if (it != mobilizers.end() && std::string(it->second.element) == "joint")
        report(v.where, "virtual_link", v.name,
               "duplicate name '" + v.name + "' (also the name of the joint" +
                   lineOf(it->second.where) +
                   "; a virtual link's implicit joint takes the link's name)");
    }
    Namespace rows;  // wires and cartilages: the rows of the length Jacobian
    for (const Wire& w : model_.wires) addName(&rows, w.name, "wire", w.where);
    for (const Cartilage& c : model_.cartilages) addName(&rows, c.name, "cartilage", c.where);
    Namespace markers;
    for (const Marker& m : model_.markers) addName(&markers, m.name, "marker", m.where);
    Namespace contact_points;
    for (const ContactPoint& p : model_.contact_points)
      addName(&contact_points, p.name, "contact_point", p.where);

    // Lookups by the first element of each name; 'ground' (reported above) is left out so
    // that it keeps meaning the world.
    duplicate_body_.assign(model_.bodies.size(), false);
    for (size_t i = 0; i < model_.bodies.size(); ++i) {
      const std::string& name = model_.bodies[i].name;
      duplicate_body_[i] = name == kGround || !body_index_.emplace(name, int(i)).second;
    }
    for (const VirtualLink& v : model_.virtual_links)
      if (v.name != kGround) link_names_.insert(v.name);
    for (const Body& b : model_.bodies) candidates_.push_back(b.name);
    for (const VirtualLink& v : model_.virtual_links) candidates_.push_back(v.name);
    candidates_.push_back(kGround);

    // Scalar (1-DOF) coordinates path points may depend on: custom joint coordinates (one
    // namespace with each other) and pin angles.
    Namespace coordinates;
    for (const Joint& j : model_.joints) {
      if (j.type == JointType::Pin) scalar_coordinates_.push_back(j.name + ".angle");
      if (j.type != JointType::Custom) continue;
      for (const JointCoordinate& q : j.coordinates) {
        if (q.name.empty()) continue;  // reported by checkJoints
        addName(&coordinates, q.name, "coordinate", q.where.line ? q.where : j.where);
        scalar_coordinates_.push_back(q.name);
      }
    }
    Namespace surfaces;
    for (const WrapSurface& w : model_.wrap_surfaces) {
      requireName(w.name, w.where, "wrap_surface", false);
      addName(&surfaces, w.name, "wrap_surface", w.where);
    }
  }

  bool isScalarCoordinate(const std::string& name) const {
    return std::find(scalar_coordinates_.begin(), scalar_coordinates_.end(), name) !=
           scalar_coordinates_.end();
  }

  std::string unknownCoordinate(const std::string& name) const {
    return "unknown coordinate '" + name +
           "' (a custom joint's coordinate or a pin joint's '<joint>.angle')" +
           didYouMean(name, scalar_coordinates_);
  }

  void checkUnitAxis(const Vec3& axis, const SourceLocation& w, const char* element,
                     const std::string& name, const std::string& what) {
    const double n = axis.norm();
    if (!axis.allFinite())
      report(w, element, name, what + " is not finite");
    else if (n == 0)
      report(w, element, name, what + " is zero");
    else if (std::abs(n - 1) > 1e-9)
      report(w, element, name, what + " is not a unit vector (norm " + shortestNumber(n) + ")");
  }

  void checkCustomJoint(const Joint& j) {
    const SourceLocation& w = j.where;
    if (j.coordinates.empty())
      report(w, "joint", j.name,
             "a custom joint needs at least one <coordinate> (use a weld joint for none)");
    std::vector<std::string> names;
    for (size_t i = 0; i < j.coordinates.size(); ++i) {
      const JointCoordinate& q = j.coordinates[i];
      const SourceLocation& at = q.where.line ? q.where : w;
      const std::string prefix = "coordinate " + (q.name.empty() ? std::to_string(i + 1) : "'" + q.name + "'") + ": ";
      if (q.name.empty()) report(at, "joint", j.name, prefix + "has no name");
      names.push_back(q.name);
      if (!std::isfinite(q.default_value))
        report(at, "joint", j.name, prefix + "default is not finite");
      if (std::isnan(q.min) || std::isnan(q.max) || !(q.min < q.max))
        report(at, "joint", j.name,
               prefix + "min must be < max (min " + shortestNumber(q.min) + ", max " +
                   shortestNumber(q.max) + ")");
      else if (q.clamped && !(q.default_value >= q.min && q.default_value <= q.max))
        report(at, "joint", j.name,
               prefix + "clamped, but its default " + shortestNumber(q.default_value) +
                   " is outside [" + shortestNumber(q.min) + ", " + shortestNumber(q.max) + "]");
    }
    std::vector<bool> used(j.coordinates.size(), false);
    for (int k = 0; k < 6; ++k) {
      const bool rotation = k < 3;
      const TransformAxis& a = rotation ? j.rotations[k] : j.translations[k - 3];
      const std::string what =
          std::string(rotation ? "rotation " : "translation ") + std::to_string(k % 3 + 1);
      // Transform axes need not be unit vectors (OpenSim normalises them; so does
      // resolveCustomJoint): finite and non-zero.
      if (!a.axis.allFinite())
        report(w, "joint", j.name, what + " axis is not finite");
      else if (a.axis.isZero(0))
        report(w, "joint", j.name, what + " axis is zero");
      if (a.coordinate.empty()) {
        if (!a.function.isConstant())
          report(w, "joint", j.name,
                 what + ": a function of no coordinate must be a constant (is " +
                     a.function.describe() + ")");
        continue;
      }
      const auto it = std::find(names.begin(), names.end(), a.coordinate);
      if (it == names.end())
        report(w, "joint", j.name,
               what + ": '" + a.coordinate + "' is not a coordinate of this joint" +
                   didYouMean(a.coordinate, names));
      else
        used[it - names.begin()] = true;
    }
    for (size_t i = 0; i < used.size(); ++i)
      if (!used[i] && !j.coordinates[i].name.empty())
        report(j.coordinates[i].where.line ? j.coordinates[i].where : w, "joint", j.name,
               "coordinate '" + j.coordinates[i].name + "' moves no transform axis");
  }

  bool isBody(const std::string& name) const { return body_index_.count(name) > 0; }
  bool isVirtualLink(const std::string& name) const {
    return link_names_.count(name) > 0 && !isBody(name);
  }

  std::string unknownBody(const std::string& name) const {
    return "unknown body '" + name + "'" + didYouMean(name, candidates_);
  }

  void checkInertia(const Body& b) {
    const Mat3& I = b.inertia_com_B_kgm2;
    if (!I.allFinite()) {
      report(b.where, "body", b.name, "inertia is not finite");
      return;
    }
    const double scale = I.cwiseAbs().maxCoeff();
    for (int r = 0; r < 3; ++r)
      for (int c = r + 1; c < 3; ++c)
        if (std::abs(I(r, c) - I(c, r)) > 1e-9 * scale) {
          report(b.where, "body", b.name,
                 "inertia is not symmetric: I(" + std::to_string(r) + "," + std::to_string(c) +
                     ") = " + shortestNumber(I(r, c)) + " but I(" + std::to_string(c) + "," +
                     std::to_string(r) + ") = " + shortestNumber(I(c, r)));
          return;
        }
    const Eigen::SelfAdjointEigenSolver<Mat3> eigen(0.5 * (I + I.transpose()),
                                                    Eigen::EigenvaluesOnly);
    const Vec3 m = eigen.eigenvalues();  // ascending
    const std::string moments =
        shortestNumber(m(0)) + ", " + shortestNumber(m(1)) + ", " + shortestNumber(m(2));
    if (!(m(0) > 0))
      report(b.where, "body", b.name,
             "inertia is not positive definite (principal moments " + moments + " kg m^2)");
    else if (m(0) + m(1) < m(2) * (1 - 1e-9))
      report(b.where, "body", b.name,
             "inertia violates the triangle inequality: principal moments " + moments +
                 " (the two smaller must add up to at least the largest)");
  }

  void checkBodies() {
    std::unordered_map<std::string, std::string> bone_owner;
    for (const Body& b : model_.bodies) {
      checkPositive(b.mass_kg, b.where, "body", b.name, "mass", false);
      checkFinite(b.com_B_m, b.where, "body", b.name, "com");
      checkInertia(b);
      for (size_t i = 0; i < b.bones.size(); ++i) {
        const std::string prefix = "bone " + std::to_string(i + 1);
        if (b.bones[i].empty()) {
          report(b.where, "body", b.name, prefix + " has no name");
          continue;
        }
        const auto [it, inserted] = bone_owner.emplace(b.bones[i], b.name);
        if (!inserted)
          report(
              b.where, "body", b.name,
              prefix + ": bone '" + b.bones[i] + "' is already part of body '" + it->second + "'");
      }
      for (size_t i = 0; i < b.geometry.size(); ++i) {
        const Geometry& g = b.geometry[i];
        const std::string prefix = "geometry " + std::to_string(i + 1) + ": ";
        const int used = sizeCountOf(g.shape);
        if (!g.size_m.allFinite()) {
          report(b.where, "body", b.name, prefix + "size is not finite");
        } else {
          for (int k = 0; k < 3; ++k) {
            if (k < used && !(g.size_m(k) > 0)) {
              report(b.where, "body", b.name,
                     prefix + "size " + std::to_string(k + 1) + " must be > 0 (is " +
                         shortestNumber(g.size_m(k)) + ")");
              break;
            }
            if (k >= used && g.size_m(k) != 0) {
              report(b.where, "body", b.name,
                     prefix + "a " + toString(g.shape) + " takes " + std::to_string(used) +
                         " size number(s); the unused entries must be 0");
              break;
            }
          }
        }
        checkFinite(g.pose.position_m, b.where, "body", b.name, prefix + "pos");
        checkFinite(g.pose.rotation_rad, b.where, "body", b.name, prefix + "rot");
      }
    }
  }

  void checkJoints() {
    for (const Joint& j : model_.joints) {
      const SourceLocation& w = j.where;
      if (j.parent.empty())
        report(w, "joint", j.name, "has no parent");
      else if (isVirtualLink(j.parent))
        report(w, "joint", j.name,
               "parent '" + j.parent + "' is a virtual link; joints connect bodies (or ground)");
      else if (j.parent != kGround && !isBody(j.parent))
        report(w, "joint", j.name, "parent: " + unknownBody(j.parent));
      if (j.child.empty())
        report(w, "joint", j.name, "has no child");
      else if (j.child == kGround)
        report(w, "joint", j.name, "child cannot be 'ground'");
      else if (isVirtualLink(j.child))
        report(w, "joint", j.name,
               "child '" + j.child +
                   "' is a virtual link; a virtual link has its own implicit "
                   "free joint");
      else if (!isBody(j.child))
        report(w, "joint", j.name, "child: " + unknownBody(j.child));
      if (!j.child.empty() && j.child == j.parent)
        report(w, "joint", j.name, "child and parent are the same body '" + j.child + "'");

      checkFinite(j.parent_frame.position_m, w, "joint", j.name, "parent_frame pos");
      checkFinite(j.parent_frame.rotation_rad, w, "joint", j.name, "parent_frame rot");
      checkFinite(j.child_frame.position_m, w, "joint", j.name, "child_frame pos");
      checkFinite(j.child_frame.rotation_rad, w, "joint", j.name, "child_frame rot");
      checkFinite(j.default_rotation_rad, w, "joint", j.name, "default rot");
      checkFinite(j.default_position_m, w, "joint", j.name, "default pos");
      if (!std::isfinite(j.default_angle_rad))
        report(w, "joint", j.name, "default angle is not finite");

      const std::string type = toString(j.type);
      if (j.type == JointType::Custom)
        checkCustomJoint(j);
      else if (!j.coordinates.empty())
        report(w, "joint", j.name,
               "coordinates apply to custom joints only (this is a " + type + ")");
      if (j.type == JointType::Pin) {
        checkUnitAxis(j.axis, w, "joint", j.name, "axis");
      } else if (j.axis != Vec3::UnitZ()) {
        report(w, "joint", j.name, "axis applies to pin joints only (this is a " + type + ")");
      }
      const bool rotates = j.type == JointType::Free || j.type == JointType::Ball;
      if (!rotates && j.default_rotation_rad.allFinite() && !j.default_rotation_rad.isZero(0))
        report(w, "joint", j.name, "a default rotation applies to free and ball joints only");
      if (j.type != JointType::Free && j.default_position_m.allFinite() &&
          !j.default_position_m.isZero(0))
        report(w, "joint", j.name, "a default position applies to free joints only");
      if (j.type != JointType::Pin && j.default_angle_rad != 0 &&
          std::isfinite(j.default_angle_rad))
        report(w, "joint", j.name, "a default angle applies to pin joints only");

      const std::vector<std::string> coords = coordinatesOf(j.type);
      std::unordered_set<std::string> seen;
      for (size_t i = 0; i < j.ranges.size(); ++i) {
        const CoordinateRange& r = j.ranges[i];
        if (r.coordinate.empty()) {
          report(w, "joint", j.name, "range " + std::to_string(i + 1) + " has no coordinate");
          continue;
        }
        const std::string prefix = "range '" + r.coordinate + "': ";
        if (std::find(coords.begin(), coords.end(), r.coordinate) == coords.end()) {
          report(w, "joint", j.name,
                 prefix + "not a coordinate of a " + type + " joint" +
                     (coords.empty() ? std::string(" (it has none)")
                                     : " (" + joinWords(coords) + ")"));
        } else if (!seen.insert(r.coordinate).second) {
          report(w, "joint", j.name, prefix + "given more than once");
        }
        if (!std::isfinite(r.min) || !std::isfinite(r.max))
          report(w, "joint", j.name, prefix + "min and max must be finite");
        else if (!(r.min < r.max))
          report(w, "joint", j.name,
                 prefix + "min must be < max (min " + shortestNumber(r.min) + ", max " +
                     shortestNumber(r.max) + ")");
      }
    }
  }

  // Every body is the child of exactly one joint and its chain of parents reaches ground.
  void checkTree() {
    const size_t n = model_.bodies.size();
    std::vector<int> parent_joint(n, -1);
    for (size_t k = 0; k < model_.joints.size(); ++k) {
      const Joint& j = model_.joints[k];
      const auto it = body_index_.find(j.child);
      if (it == body_index_.end()) continue;
      const int b = it->second;
      if (parent_joint[b] < 0) {
        parent_joint[b] = int(k);
      } else {
        const Joint& first = model_.joints[parent_joint[b]];
        report(j.where, "joint", j.name,
               "body '" + j.child + "' is already the child of joint '" + first.name + "'" +
                   lineOf(first.where) + "; every body has exactly one parent joint");
      }
    }
    for (size_t b = 0; b < n; ++b)
      if (parent_joint[b] < 0 && !duplicate_body_[b] && !model_.bodies[b].name.empty())
        report(model_.bodies[b].where, "body", model_.bodies[b].name,
               "is not the child of any joint (every body needs a joint to its parent)");

    // Walk up the parents; 1 = on the current path, 2 = reaches ground, 3 = does not.
    std::vector<int> state(n, 0);
    for (size_t start = 0; start < n; ++start) {
      if (state[start] != 0) continue;
      std::vector<int> path;
      int result = 3;
      int current = int(start);
      while (true) {
        if (state[current] == 1) {
          reportCycle(path, current, parent_joint);
          break;
        }
        if (state[current] >= 2) {
          result = state[current];
          break;
        }
        state[current] = 1;
        path.push_back(current);
        const int k = parent_joint[current];
        if (k < 0) break;  // reported above
        const Joint& j = model_.joints[k];
        if (j.parent == kGround) {
          result = 2;
          break;
        }
        const auto it = body_index_.find(j.parent);
        if (it == body_index_.end() || j.parent == j.child) break;  // reported by checkJoints
        current = it->second;
      }
      for (int b : path) state[b] = result;
    }
  }

  void reportCycle(const std::vector<int>& path, int first, const std::vector<int>& parent_joint) {
    const auto begin = std::find(path.begin(), path.end(), first);
    std::string chain;
    for (auto it = begin; it != path.end(); ++it) chain += model_.bodies[*it].name + " -> ";
    chain += model_.bodies[first].name;
    const Joint& j = model_.joints[parent_joint[first]];
    report(j.where, "joint", j.name,
           "the joints form a cycle that never reaches ground (child -> parent): " + chain);
  }

  void checkVirtualLinks() {
    for (const VirtualLink& v : model_.virtual_links) {
      if (v.parent.empty())
        report(v.where, "virtual_link", v.name, "has no parent");
      else if (isVirtualLink(v.parent))
        report(v.where, "virtual_link", v.name,
               "parent '" + v.parent + "' is a virtual link; the parent must be a body or ground");
      else if (v.parent != kGround && !isBody(v.parent))
        report(v.where, "virtual_link", v.name, "parent: " + unknownBody(v.parent));
      checkFinite(v.default_pose.position_m, v.where, "virtual_link", v.name, "pos");
      checkFinite(v.default_pose.rotation_rad, v.where, "virtual_link", v.name, "rot");
    }
  }

  bool isLink(const std::string& name) const {
    return name == kGround || isBody(name) || link_names_.count(name) > 0;
  }

  // A wire or cartilage point; returns false if its body is missing or unknown.
  bool checkPoint(const AttachmentPoint& p, size_t index, const SourceLocation& where,
                  const char* element, const std::string& name) {
    const std::string prefix = "point " + std::to_string(index + 1);
    checkFinite(p.position_m, where, element, name, prefix + ": pos");
    if (!p.condition_coordinate.empty()) {
      if (!isScalarCoordinate(p.condition_coordinate))
        report(where, element, name, prefix + ": condition: " + unknownCoordinate(p.condition_coordinate));
      if (std::isnan(p.condition_min) || std::isnan(p.condition_max) ||
          !(p.condition_min <= p.condition_max))
        report(where, element, name,
               prefix + ": condition_range must have min <= max (" +
                   shortestNumber(p.condition_min) + ", " + shortestNumber(p.condition_max) + ")");
    }
    if (p.moving) {
      for (int k = 0; k < 3; ++k) {
        const std::string& q = p.moving->coordinate[k];
        if (!q.empty() && !isScalarCoordinate(q))
          report(where, element, name,
                 prefix + ": moving " + "xyz"[k] + ": " + unknownCoordinate(q));
      }
    }
    if (p.body.empty()) {
      report(where, element, name, prefix + " has no body");
      return false;
    }
    if (!isLink(p.body)) {
      report(where, element, name, prefix + ": " + unknownBody(p.body));
      return false;
    }
    return true;
  }

  void checkWires() {
    for (const Wire& w : model_.wires) {
      const SourceLocation& at = w.where;
      bool bodies_known = true;
      for (size_t i = 0; i < w.points.size(); ++i)
        bodies_known = checkPoint(w.points[i], i, at, "wire", w.name) && bodies_known;
      if (w.points.size() < 2) {
        report(at, "wire", w.name,
               "has " + std::to_string(w.points.size()) +
                   (w.points.size() == 1 ? " point" : " points") +
                   "; a wire needs at least 2 (origin and end)");
      } else if (bodies_known) {
        bool distinct = false;
        for (const AttachmentPoint& p : w.points) distinct |= p.body != w.points[0].body;
        if (!distinct)
          report(at, "wire", w.name,
                 "all " + std::to_string(w.points.size()) + " points are on '" + w.points[0].body +
                     "'; a wire needs points on at least two different bodies");
      }

      if (!w.muscle.empty()) {
        if (w.kind != WireKind::Tendon) {
          report(
              at, "wire", w.name,
              std::string("'muscle' applies to tendons only (this is a ") + toString(w.kind) + ")");
        } else {
          const int m = model_.findWire(w.muscle);
          if (m < 0)
            report(
                at, "wire", w.name,
                "coupled to unknown muscle '" + w.muscle + "'" + didYouMean(w.muscle, muscles()));
          else if (model_.wires[m].kind != WireKind::Muscle)
            report(at, "wire", w.name,
                   "coupled to '" + w.muscle + "', which is a " + toString(model_.wires[m].kind) +
                       ", not a muscle");
        }
      }
      if (w.stiffness_N_per_m)
        checkPositive(*w.stiffness_N_per_m, at, "wire", w.name, "stiffness", false);
      if (w.damping_Ns_per_m)
        checkPositive(*w.damping_Ns_per_m, at, "wire", w.name, "damping", true);
      if (w.slack_length_m)
        checkPositive(*w.slack_length_m, at, "wire", w.name, "slack_length", false);
      if (w.max_isometric_force_N) {
        if (w.kind != WireKind::Muscle)
          report(at, "wire", w.name,
                 std::string("max_isometric_force applies to muscles only (this is a ") +
                     toString(w.kind) + ")");
        checkPositive(*w.max_isometric_force_N, at, "wire", w.name, "max_isometric_force", false);
      }
      const std::pair<const char*, const std::optional<double>*> muscle_params[] = {
          {"optimal_fiber_length", &w.optimal_fiber_length_m},
          {"tendon_slack_length", &w.tendon_slack_length_m},
          {"pennation_angle", &w.pennation_angle_rad},
          {"max_contraction_velocity", &w.max_contraction_velocity_per_s}};
      for (const auto& [attr, value] : muscle_params) {
        if (!*value) continue;
        if (w.kind != WireKind::Muscle)
          report(at, "wire", w.name,
                 std::string(attr) + " applies to muscles only (this is a " + toString(w.kind) +
                     ")");
        const bool zero_ok = std::string(attr) == "pennation_angle" ||
                             std::string(attr) == "tendon_slack_length";
        checkPositive(**value, at, "wire", w.name, attr, zero_ok);
      }
      if (w.pennation_angle_rad && !(*w.pennation_angle_rad < 1.5))
        report(at, "wire", w.name,
               "pennation_angle " + std::to_string(*w.pennation_angle_rad) +
                   " rad: must be below 1.5 rad (86 deg)");
      if (w.failure_load_N)
        checkPositive(*w.failure_load_N, at, "wire", w.name, "failure_load", false);
      checkWireWraps(w);
    }
  }

  void checkWireWraps(const Wire& w) {
    std::vector<std::string> surfaces;
    for (const WrapSurface& s : model_.wrap_surfaces) surfaces.push_back(s.name);
    const int n = static_cast<int>(w.points.size());
    for (size_t i = 0; i < w.wraps.size(); ++i) {
      const WireWrap& r = w.wraps[i];
      const std::string prefix = "wrap " + std::to_string(i + 1) + ": ";
      if (!r.surface.empty() && model_.findWrapSurface(r.surface) < 0)
        report(w.where, "wire", w.name,
               prefix + "unknown wrap surface '" + r.surface + "'" + didYouMean(r.surface, surfaces));
      const int b = r.range_begin < 0 ? 0 : r.range_begin;
      const int e = r.range_end < 0 ? n - 1 : r.range_end;
      if (r.range_begin < -1 || r.range_end < -1 || b >= n || e >= n || b >= e)
        report(w.where, "wire", w.name,
               prefix + "range " + std::to_string(r.range_begin) + " " +
                   std::to_string(r.range_end) + " does not name two points of the wire's " +
                   std::to_string(n) + " in order (0-based, -1 = the first / last point)");
    }
  }

  void checkWrapSurfaces() {
    for (const WrapSurface& s : model_.wrap_surfaces) {
      if (s.body.empty())
        report(s.where, "wrap_surface", s.name, "has no body");
      else if (s.body != kGround && !isLink(s.body))
        report(s.where, "wrap_surface", s.name, unknownBody(s.body));
      checkFinite(s.pose.position_m, s.where, "wrap_surface", s.name, "pos");
      checkFinite(s.pose.rotation_rad, s.where, "wrap_surface", s.name, "rot");
      const int n = dimensionCountOf(s.shape);
      for (int k = 0; k < n; ++k)
        checkPositive(s.dimensions_m[k], s.where, "wrap_surface", s.name,
                      "dimension " + std::to_string(k + 1), false);
      if (s.shape == WrapSurface::Shape::Torus && s.dimensions_m[0] >= s.dimensions_m[1])
        report(s.where, "wrap_surface", s.name,
               "a torus's inner (tube) radius must be below its outer radius");
      const std::vector<std::string>& quadrants = wrapQuadrants();
      if (std::find(quadrants.begin(), quadrants.end(), s.quadrant) == quadrants.end())
        report(s.where, "wrap_surface", s.name,
               "unknown quadrant '" + s.quadrant + "' (all, +x, -x, +y, -y, +z or -z)" +
                   didYouMean(s.quadrant, quadrants));
    }
  }

  std::vector<std::string> muscles() const {
    std::vector<std::string> names;
    for (const Wire& w : model_.wires)
      if (w.kind == WireKind::Muscle) names.push_back(w.name);
    return names;
  }

  void checkCartilages() {
    for (size_t i = 0; i < model_.cartilages.size(); ++i) {
      const Cartilage& c = model_.cartilages[i];
      const SourceLocation& at = c.where;
      const int given = hints_ ? hints_->cartilage_point_count[i] : 2;  // parser reports < 2
      const bool a_known = given >= 1 && checkPoint(c.a, 0, at, "cartilage", c.name);
      const bool b_known = given >= 2 && checkPoint(c.b, 1, at, "cartilage", c.name);
      if (a_known && b_known && c.a.body == c.b.body)
        report(at, "cartilage", c.name,
               "both points are on '" + c.a.body + "'; they must be on two different bodies");
      checkPositive(c.stiffness_N_per_m, at, "cartilage", c.name, "stiffness", false);
      checkPositive(c.damping_Ns_per_m, at, "cartilage", c.name, "damping", true);
      checkPositive(c.contact_area_m2, at, "cartilage", c.name, "contact_area", false);
      if (c.rest_length_m)
        checkPositive(*c.rest_length_m, at, "cartilage", c.name, "rest_length", false);
      if (c.failure_load_N)
        checkPositive(*c.failure_load_N, at, "cartilage", c.name, "failure_load", false);
    }
  }

  void checkFixedBodies() {
    std::map<std::string, int> seen;
    for (const FixedBody& f : model_.fixed_bodies) {
      if (f.body.empty())
        report(f.where, "fixed", "", "has no body");
      else if (!isBody(f.body))
        report(f.where, "fixed", f.body, unknownBody(f.body));
      else if (!seen.emplace(f.body, f.where.line).second)
        report(f.where, "fixed", f.body,
               "body '" + f.body + "' is fixed more than once (first at line " +
                   std::to_string(seen[f.body]) + ")");
    }
  }

  void checkJointLimits() {
    std::map<std::string, int> seen;
    for (const JointLimit& l : model_.joint_limits) {
      for (std::string& message : checkJointLimit(l, model_))
        report(l.where, "joint_limit", l.joint, std::move(message));
      if (!l.joint.empty() && !seen.emplace(l.joint, l.where.line).second)
        report(l.where, "joint_limit", l.joint,
               "joint '" + l.joint + "' has more than one <joint_limit> (first at line " +
                   std::to_string(seen[l.joint]) + ")");
    }
  }

  // A point fixed on a body (marker, contact point): the body exists and is not a virtual
  // link, the position is finite.
  void checkPointOnBody(const SourceLocation& where, const char* element, const char* plural,
                        const std::string& name, const std::string& body, const Vec3& pos) {
    if (body.empty())
      report(where, element, name, "has no body");
    else if (isVirtualLink(body))
      report(where, element, name,
             "body '" + body + "' is a virtual link; " + plural + " go on bodies");
    else if (!isBody(body))
      report(where, element, name, unknownBody(body));
    checkFinite(pos, where, element, name, "pos");
  }

  void checkMarkers() {
    for (const Marker& m : model_.markers) {
      checkPointOnBody(m.where, "marker", "markers", m.name, m.body, m.position_m);
      checkPositive(m.weight, m.where, "marker", m.name, "weight", true);
    }
  }

  void checkContactPoints() {
    for (const ContactPoint& p : model_.contact_points)
      checkPointOnBody(p.where, "contact_point", "contact points", p.name, p.body, p.position_m);
  }

  const Model& model_;
  const ParseHints* hints_;
  std::vector<Diagnostic> problems_;
  std::unordered_map<std::string, int> body_index_;  // first body of each name
  std::vector<bool> duplicate_body_;                 // bodies whose name was taken
  std::unordered_set<std::string> link_names_;       // virtual links
  std::vector<std::string> candidates_;              // for "did you mean"
  std::vector<std::string> scalar_coordinates_;      // custom coordinates, "<pin>.angle"
};

// ---------------------------------------------------------------------------------------
// Parser

// Where a parser diagnostic points: the line of the XML element at fault, the element kind
// and name of the model element it belongs to, and a prefix for sub-elements ("point 2: ").
struct Context {
  int line = 0;
  std::string element;
  std::string name;
  std::string prefix;
};

class Parser {
 public:
  explicit Parser(std::string label) : label_(std::move(label)) {}

  Model parse(const XMLElement* root) {
    Model model;
    hints_.root = locate(root);
    for (SourceLocation& d : hints_.defaults) d = SourceLocation{label_, 0};
    parseRoot(root, &model);
    applyCartilageDefaults(&model);
    return model;
  }

  std::vector<Diagnostic> problems;
  const ParseHints& hints() const { return hints_; }

 private:
  SourceLocation locate(const XMLElement* e) const {
    return SourceLocation{label_, e->GetLineNum()};
  }

  void report(const Context& c, const std::string& message) {
    problems.push_back(Diagnostic{label_, c.line, c.element, c.name, c.prefix + message});
  }

  static std::string attribute(const XMLElement* e, const char* name) {
    const char* value = e->Attribute(name);
    return value ? value : "";
  }

  // Context of a model element (`element` is its tag).
  static Context contextOf(const XMLElement* e) {
    return Context{e->GetLineNum(), e->Name(), attribute(e, "name"), ""};
  }
  // Context of a sub-element: reported under its owner, on its own line.
  static Context subContext(const Context& owner, const XMLElement* e, const std::string& prefix) {
    return Context{e->GetLineNum(), owner.element, owner.name, prefix};
  }

  void checkAttributes(const XMLElement* e, const Context& c,
                       const std::vector<std::string>& allowed) {
    for (const tinyxml2::XMLAttribute* a = e->FirstAttribute(); a; a = a->Next()) {
      if (std::find(allowed.begin(), allowed.end(), a->Name()) == allowed.end())
        report(c, std::string("unknown attribute '") + a->Name() + "' on <" + e->Name() + ">" +
                      didYouMean(a->Name(), allowed));
    }
  }

  // The child elements of `e`; text between them is reported as an error.
  std::vector<const XMLElement*> children(const XMLElement* e, const Context& c) {
    std::vector<const XMLElement*> elements;
    for (const XMLNode* node = e->FirstChild(); node; node = node->NextSibling()) {
      if (const XMLElement* child = node->ToElement())
        elements.push_back(child);
      else if (node->ToText())
        report(Context{node->GetLineNum(), c.element, c.name, c.prefix},
               std::string("unexpected text in <") + e->Name() + ">");
    }
    return elements;
  }

  void unknownChild(const XMLElement* child, const Context& owner,
                    const std::vector<std::string>& allowed, const char* parent_tag) {
    Context c = owner;
    c.line = child->GetLineNum();
    c.prefix.clear();
    report(c, std::string("unknown element <") + child->Name() + "> in <" + parent_tag + ">" +
                  (allowed.empty() ? std::string(" (it takes no child elements)")
                                   : didYouMean(child->Name(), allowed)));
  }

  // A number attribute; empty if absent or unreadable (reported).
  std::optional<double> number(const XMLElement* e, const char* attr, const Context& c) {
    const char* text = e->Attribute(attr);
    if (!text) return std::nullopt;
    const std::vector<std::string_view> tokens = text::splitWhitespace(text, kXmlSpace);
    double value = 0;
    std::string why;
    if (tokens.size() != 1)
      why = tokens.empty() ? "is empty" : "'" + std::string(text) + "' is not a single number";
    else if (parseNumber(tokens[0], &value, &why))
      return value;
    report(c, std::string("attribute '") + attr + "': " + why);
    return std::nullopt;
  }

  // A required number; `placeholder` if absent or unreadable (both reported).
  double requiredNumber(const XMLElement* e, const char* attr, const Context& c,
                        double placeholder) {
    if (!e->Attribute(attr)) {
      report(c, std::string("missing attribute '") + attr + "'");
      return placeholder;
    }
    return number(e, attr, c).value_or(placeholder);
  }

  // A list of numbers whose length is one of `counts` (empty `counts`: any length >= 1);
  // empty if absent or bad (reported).
  std::optional<std::vector<double>> numbers(const XMLElement* e, const char* attr,
                                             const Context& c, const std::vector<int>& counts) {
    const char* text = e->Attribute(attr);
    if (!text) return std::nullopt;
    const std::vector<std::string_view> tokens = text::splitWhitespace(text, kXmlSpace);
    std::vector<double> values(tokens.size());
    bool ok = true;
    for (size_t i = 0; i < tokens.size(); ++i) {
      std::string why;
      if (!parseNumber(tokens[i], &values[i], &why)) {
        report(c, std::string("attribute '") + attr + "': " + why);
        ok = false;
      }
    }
    if (counts.empty() && tokens.empty()) {
      report(c, std::string("attribute '") + attr + "' is empty");
      ok = false;
    } else if (!counts.empty() &&
               std::find(counts.begin(), counts.end(), int(tokens.size())) == counts.end()) {
      std::string expected;
      for (size_t i = 0; i < counts.size(); ++i)
        expected += (i == 0 ? "" : " or ") + std::to_string(counts[i]);
      report(c, std::string("attribute '") + attr + "' needs " + expected + " numbers, got " +
                    std::to_string(tokens.size()) + " ('" + text + "')");
      ok = false;
    }
    if (!ok) return std::nullopt;
    return values;
  }

  // A 3-vector attribute; `fallback` if absent or bad.
  Vec3 vec3(const XMLElement* e, const char* attr, const Context& c, const Vec3& fallback) {
    const auto values = numbers(e, attr, c, {3});
    return values ? Vec3((*values)[0], (*values)[1], (*values)[2]) : fallback;
  }

  Vec3 requiredVec3(const XMLElement* e, const char* attr, const Context& c) {
    if (!e->Attribute(attr)) report(c, std::string("missing attribute '") + attr + "'");
    return vec3(e, attr, c, Vec3::Zero());
  }

  FramePose framePose(const XMLElement* e, const Context& c) {
    FramePose pose;
    pose.position_m = vec3(e, "pos", c, Vec3::Zero());
    pose.rotation_rad = vec3(e, "rot", c, Vec3::Zero());
    return pose;
  }

  // Reports a second <tag> in one owner.
  bool once(const XMLElement* child, const Context& owner, int* seen_line) {
    if (*seen_line == 0) {
      *seen_line = child->GetLineNum();
      return true;
    }
    Context c = owner;
    c.line = child->GetLineNum();
    report(c, std::string("more than one <") + child->Name() + "> (the first is at line " +
                  std::to_string(*seen_line) + ")");
    return false;
  }

  void parseRoot(const XMLElement* root, Model* model) {
    const Context c = contextOf(root);
    checkAttributes(root, c, {"version", "name", "gravity"});
    const char* version = root->Attribute("version");
    if (!version) {
      report(c, "missing attribute 'version' (this library reads version 1)");
    } else if (std::string(version) != std::to_string(Model::kFormatVersion)) {
      report(c, std::string("unsupported format version '") + version +
                    "' (this library reads version " + std::to_string(Model::kFormatVersion) + ")");
    }
    model->name = attribute(root, "name");
    model->gravity_m_per_s2 = vec3(root, "gravity", c, model->gravity_m_per_s2);

    const std::vector<std::string> allowed = {"description",  "defaults",   "body",      "joint",
                                              "virtual_link", "wire",       "cartilage", "marker",
                                              "fixed",        "joint_limit", "contact_point",
                                              "wrap_surface"};
    int description_line = 0;
    for (const XMLElement* e : children(root, c)) {
      const std::string tag = e->Name();
      if (tag == "description") {
        if (once(e, c, &description_line)) model->description = parseDescription(e, c);
      } else if (tag == "defaults") {
        parseDefaults(e, model);
      } else if (tag == "body") {
        model->bodies.push_back(parseBody(e));
      } else if (tag == "joint") {
        model->joints.push_back(parseJoint(e));
      } else if (tag == "virtual_link") {
        model->virtual_links.push_back(parseVirtualLink(e));
      } else if (tag == "wire") {
        model->wires.push_back(parseWire(e));
      } else if (tag == "cartilage") {
        model->cartilages.push_back(parseCartilage(e, model->cartilages.size()));
      } else if (tag == "marker") {
        model->markers.push_back(parseMarker(e));
      } else if (tag == "fixed") {
        const Context fc = contextOf(e);
        checkAttributes(e, fc, {"body"});
        for (const XMLElement* x : children(e, fc)) unknownChild(x, fc, {}, "fixed");
        model->fixed_bodies.push_back(FixedBody{attribute(e, "body"), locate(e)});
      } else if (tag == "joint_limit") {
        model->joint_limits.push_back(parseJointLimit(e));
      } else if (tag == "contact_point") {
        model->contact_points.push_back(parseContactPoint(e));
      } else if (tag == "wrap_surface") {
        model->wrap_surfaces.push_back(parseWrapSurface(e));
      } else {
        unknownChild(e, c, allowed, "somato_model");
      }
    }
  }

  std::string parseDescription(const XMLElement* e, const Context& owner) {
    const Context c = subContext(owner, e, "description: ");
    checkAttributes(e, c, {});
    std::string text;
    for (const XMLNode* node = e->FirstChild(); node; node = node->NextSibling()) {
      if (node->ToText())
        text += node->Value();
      else if (const XMLElement* child = node->ToElement())
        unknownChild(child, owner, {}, "description");
    }
    return text;
  }

  void parseDefaults(const XMLElement* e, Model* model) {
    Context c = contextOf(e);
    checkAttributes(e, c, {"kind", "stiffness", "damping", "failure_load"});
    const char* kind_text = e->Attribute("kind");
    int kind = -1;
    for (int k = 0; k < 4 && kind_text; ++k)
      if (std::string(kind_text) == kDefaultKinds[k]) kind = k;
    if (kind >= 0) c.prefix = std::string("kind '") + kDefaultKinds[kind] + "': ";
    const std::optional<double> stiffness = number(e, "stiffness", c);
    const std::optional<double> damping = number(e, "damping", c);
    const std::optional<double> failure_load = number(e, "failure_load", c);
    for (const XMLElement* child : children(e, c)) unknownChild(child, c, {}, "defaults");
    if (!kind_text) {
      report(c, "missing attribute 'kind' (muscle, tendon, ligament or cartilage)");
      return;
    }
    if (kind < 0) {
      report(c, std::string("unknown kind '") + kind_text +
                    "' (expected muscle, tendon, ligament or cartilage)");
      return;
    }
    if (hints_.defaults[kind].line > 0) {
      report(c, "more than one <defaults> for this kind (the first is at line " +
                    std::to_string(hints_.defaults[kind].line) + ")");
      return;
    }
    hints_.defaults[kind] = locate(e);
    KindDefaults& d = defaultsOf(*model, kind);
    d.stiffness_N_per_m = stiffness;
    d.damping_Ns_per_m = damping;
    d.failure_load_N = failure_load;
  }

  Body parseBody(const XMLElement* e) {
    const Context c = contextOf(e);
    checkAttributes(e, c, {"name", "mass", "com", "inertia", "region"});
    Body body;
    body.where = locate(e);
    body.name = attribute(e, "name");
    body.region = attribute(e, "region");
    body.mass_kg = requiredNumber(e, "mass", c, 1.0);
    body.com_B_m = vec3(e, "com", c, Vec3::Zero());
    if (!e->Attribute("inertia")) report(c, "missing attribute 'inertia'");
    if (const auto inertia = numbers(e, "inertia", c, {9, 3})) {
      const std::vector<double>& v = *inertia;
      if (v.size() == 3)
        body.inertia_com_B_kgm2 = Vec3(v[0], v[1], v[2]).asDiagonal();
      else
        for (int r = 0; r < 3; ++r)
          for (int k = 0; k < 3; ++k) body.inertia_com_B_kgm2(r, k) = v[3 * r + k];
    }
    for (const XMLElement* child : children(e, c)) {
      const std::string tag = child->Name();
      if (tag == "bone") {
        const Context bc =
            subContext(c, child, "bone " + std::to_string(body.bones.size() + 1) + ": ");
        checkAttributes(child, bc, {"name"});
        for (const XMLElement* x : children(child, bc)) unknownChild(x, bc, {}, "bone");
        body.bones.push_back(attribute(child, "name"));
      } else if (tag == "geometry") {
        body.geometry.push_back(parseGeometry(
            child,
            subContext(c, child, "geometry " + std::to_string(body.geometry.size() + 1) + ": ")));
      } else {
        unknownChild(child, c, {"bone", "geometry"}, "body");
      }
    }
    return body;
  }

  Geometry parseGeometry(const XMLElement* e, const Context& c) {
    checkAttributes(e, c, {"shape", "size", "pos", "rot"});
    for (const XMLElement* x : children(e, c)) unknownChild(x, c, {}, "geometry");
    Geometry g;
    const char* shape = e->Attribute("shape");
    bool shape_known = false;
    if (!shape)
      report(c, "missing attribute 'shape'");
    else if (!(shape_known = parseShape(shape, &g.shape)))
      report(c, std::string("unknown shape '") + shape +
                    "' (expected sphere, capsule, cylinder, box or ellipsoid)");
    const int count = sizeCountOf(g.shape);
    g.size_m = Vec3::Zero();
    g.size_m.head(count).setOnes();  // placeholder
    if (!e->Attribute("size")) report(c, "missing attribute 'size'");
    const std::vector<int> counts =
        shape_known ? std::vector<int>{count} : std::vector<int>{1, 2, 3};
    if (const auto size = numbers(e, "size", c, counts); size && shape_known)
      for (int k = 0; k < count; ++k) g.size_m(k) = (*size)[k];
    g.pose = framePose(e, c);
    return g;
  }

  Joint parseJoint(const XMLElement* e) {
    const Context c = contextOf(e);
    checkAttributes(e, c, {"name", "type", "parent", "child", "axis"});
    Joint joint;
    joint.where = locate(e);
    joint.name = attribute(e, "name");
    joint.parent = attribute(e, "parent");
    joint.child = attribute(e, "child");
    const char* type = e->Attribute("type");
    bool type_known = false;
    if (!type)
      report(c, "missing attribute 'type' (free, ball, pin, weld or custom)");
    else if (!(type_known = parseJointType(type, &joint.type)))
      report(c, std::string("unknown joint type '") + type +
                    "' (expected free, ball, pin, weld or custom)" +
                    didYouMean(type, {"free", "ball", "pin", "weld", "custom"}));
    const std::string type_name = toString(joint.type);

    if (e->Attribute("axis")) {
      const Vec3 axis = vec3(e, "axis", c, Vec3::UnitZ());
      if (type_known && joint.type != JointType::Pin) {
        report(c, "attribute 'axis' applies to pin joints only (this is a " + type_name + ")");
      } else if (type_known) {
        // Normalise; a vector that is unit to rounding is kept bit for bit (round trips).
        const double n = axis.norm();
        joint.axis = (n > 0 && std::abs(n - 1) > 8 * std::numeric_limits<double>::epsilon())
                         ? Vec3(axis / n)
                         : axis;
      }
    }

    int parent_frame_line = 0, child_frame_line = 0, default_line = 0;
    int rotation_count = 0, translation_count = 0;
    std::vector<CoordinateRange> ranges;
    const bool custom = type_known && joint.type == JointType::Custom;
    for (const XMLElement* child : children(e, c)) {
      const std::string tag = child->Name();
      if ((tag == "coordinate" || tag == "rotation" || tag == "translation") && type_known &&
          !custom) {
        report(subContext(c, child, ""),
               "<" + tag + "> applies to custom joints only (this is a " + type_name + ")");
        continue;
      }
      if (tag == "coordinate") {
        joint.coordinates.push_back(parseJointCoordinate(
            child,
            subContext(c, child, "coordinate " + std::to_string(joint.coordinates.size() + 1) + ": ")));
      } else if (tag == "rotation" || tag == "translation") {
        int& count = tag == "rotation" ? rotation_count : translation_count;
        const Context ac = subContext(c, child, tag + " " + std::to_string(count + 1) + ": ");
        if (count == 3) {
          report(ac, "a custom joint has exactly 3 <" + tag + "> axes");
          continue;
        }
        (tag == "rotation" ? joint.rotations : joint.translations)[count++] =
            parseTransformAxis(child, ac, tag == "rotation");
      } else if (tag == "parent_frame" || tag == "child_frame") {
        const Context fc = subContext(c, child, tag + ": ");
        checkAttributes(child, fc, {"pos", "rot"});
        for (const XMLElement* x : children(child, fc)) unknownChild(x, fc, {}, tag.c_str());
        const FramePose pose = framePose(child, fc);
        if (once(child, c, tag == "parent_frame" ? &parent_frame_line : &child_frame_line))
          (tag == "parent_frame" ? joint.parent_frame : joint.child_frame) = pose;
      } else if (tag == "default") {
        const Context dc = subContext(c, child, "default: ");
        checkAttributes(child, dc, {"rot", "pos", "angle"});
        for (const XMLElement* x : children(child, dc)) unknownChild(x, dc, {}, "default");
        if (!once(child, c, &default_line)) continue;
        parseJointDefault(child, dc, type_known, &joint);
      } else if (tag == "range") {
        const Context rc =
            subContext(c, child, "range " + std::to_string(ranges.size() + 1) + ": ");
        checkAttributes(child, rc, {"coord", "min", "max"});
        for (const XMLElement* x : children(child, rc)) unknownChild(x, rc, {}, "range");
        CoordinateRange range;
        range.coordinate = attribute(child, "coord");
        const double nan = std::numeric_limits<double>::quiet_NaN();
        range.min = requiredNumber(child, "min", rc, nan);
        range.max = requiredNumber(child, "max", rc, nan);
        // Placeholders for unreadable bounds keep min < max (reported once).
        if (std::isnan(range.min))
          range.min = std::isnan(range.max) ? 0.0 : range.max - 1 - std::abs(range.max);
        if (std::isnan(range.max)) range.max = range.min + 1 + std::abs(range.min);
        ranges.push_back(range);
      } else {
        unknownChild(child, c,
                     {"parent_frame", "child_frame", "default", "range", "coordinate", "rotation",
                      "translation"},
                     "joint");
      }
    }
    if (custom) {
      if (rotation_count != 3 || translation_count != 3)
        report(c, "a custom joint has exactly 3 <rotation> and 3 <translation> axes (has " +
                      std::to_string(rotation_count) + " and " +
                      std::to_string(translation_count) + ")");
      if (!ranges.empty())
        report(c, "a custom joint's ranges are the min and max of its <coordinate> elements, "
                  "not <range>");
    } else if (type_known) {
      joint.ranges = ranges;  // their validity depends on the type
    }
    return joint;
  }

  JointCoordinate parseJointCoordinate(const XMLElement* e, const Context& c) {
    checkAttributes(e, c, {"name", "rotational", "default", "min", "max", "clamped"});
    for (const XMLElement* x : children(e, c)) unknownChild(x, c, {}, "coordinate");
    JointCoordinate q;
    q.where = locate(e);
    q.name = attribute(e, "name");
    q.rotational = flag(e, "rotational", c, true);
    q.clamped = flag(e, "clamped", c, false);
    q.default_value = number(e, "default", c).value_or(0.0);
    if (const auto v = number(e, "min", c)) q.min = *v;
    if (const auto v = number(e, "max", c)) q.max = *v;
    return q;
  }

  // "true" / "false" attribute; `fallback` if absent or bad (reported).
  bool flag(const XMLElement* e, const char* attr, const Context& c, bool fallback) {
    const char* text = e->Attribute(attr);
    if (!text) return fallback;
    if (std::string(text) == "true") return true;
    if (std::string(text) == "false") return false;
    report(c, std::string("attribute '") + attr + "': '" + text + "' is not true or false");
    return fallback;
  }

  // <rotation>/<translation axis= [coordinate=]> with an optional function element: without
  // one the axis follows its coordinate one to one (or is fixed at 0 without a coordinate).
  TransformAxis parseTransformAxis(const XMLElement* e, const Context& c, bool rotation) {
    checkAttributes(e, c, {"axis", "coordinate"});
    TransformAxis axis;
    axis.axis = requiredVec3(e, "axis", c);
    axis.coordinate = attribute(e, "coordinate");
    axis.function =
        axis.coordinate.empty() ? ScalarFunction::constant(0) : ScalarFunction::linear(1, 0);
    int function_line = 0;
    for (const XMLElement* child : children(e, c)) {
      if (!isFunctionTag(child->Name())) {
        unknownChild(child, c, functionTags(), rotation ? "rotation" : "translation");
        continue;
      }
      if (!once(child, c, &function_line)) continue;
      if (const std::optional<ScalarFunction> f = parseFunction(child, c)) axis.function = *f;
    }
    return axis;
  }

  static bool isFunctionTag(const std::string& tag) {
    const std::vector<std::string>& tags = functionTags();
    return std::find(tags.begin(), tags.end(), tag) != tags.end();
  }

  // A function element (docs/model-format.md, "Functions"); empty if it is bad (reported).
  std::optional<ScalarFunction> parseFunction(const XMLElement* e, const Context& owner) {
    const std::string tag = e->Name();
    const Context c = subContext(owner, e, owner.prefix + "<" + tag + ">: ");
    std::optional<ScalarFunction> f;
    const auto required = [&](const char* attr, const std::vector<int>& counts) {
      if (!e->Attribute(attr)) report(c, std::string("missing attribute '") + attr + "'");
      return numbers(e, attr, c, counts);
    };
    const std::vector<int> any_count;  // any number of values
    try {
      if (tag == "constant") {
        checkAttributes(e, c, {"value", "scale"});
        f = ScalarFunction::constant(requiredNumber(e, "value", c, 0.0));
      } else if (tag == "linear") {
        checkAttributes(e, c, {"slope", "intercept", "scale"});
        f = ScalarFunction::linear(requiredNumber(e, "slope", c, 1.0),
                                   number(e, "intercept", c).value_or(0.0));
      } else if (tag == "polynomial") {
        checkAttributes(e, c, {"coefficients", "scale"});
        if (const auto k = required("coefficients", any_count)) f = ScalarFunction::polynomial(*k);
      } else {
        checkAttributes(e, c, {"x", "y", "scale"});
        const auto x = required("x", any_count);
        const auto y = required("y", any_count);
        if (x && y) {
          if (tag == "piecewise_linear")
            f = ScalarFunction::piecewiseLinear(*x, *y);
          else if (tag == "natural_cubic_spline")
            f = ScalarFunction::naturalCubicSpline(*x, *y);
          else
            f = ScalarFunction::simmSpline(*x, *y);
        }
      }
      if (f && e->Attribute("scale")) {
        if (const auto k = number(e, "scale", c)) f = f->scaled(*k);
      }
    } catch (const std::invalid_argument& error) {  // its text names the function kind
      report(Context{c.line, c.element, c.name, owner.prefix}, error.what());
      f.reset();
    }
    int of_line = 0;
    for (const XMLElement* child : children(e, c)) {
      if (std::string(child->Name()) != "of") {
        unknownChild(child, c, {"of"}, tag.c_str());
        continue;
      }
      if (!once(child, c, &of_line)) continue;
      const Context oc = subContext(c, child, c.prefix + "<of>: ");
      checkAttributes(child, oc, {});
      int inner_line = 0;
      std::optional<ScalarFunction> inner;
      for (const XMLElement* x : children(child, oc)) {
        if (!isFunctionTag(x->Name())) {
          unknownChild(x, oc, functionTags(), "of");
          continue;
        }
        if (once(x, oc, &inner_line)) inner = parseFunction(x, oc);
      }
      if (!inner_line) report(oc, "<of> holds the inner function element");
      if (f && inner) f = f->composed(*inner);
    }
    return f;
  }

  void parseJointDefault(const XMLElement* e, const Context& c, bool type_known, Joint* joint) {
    const std::string type = toString(joint->type);
    const bool rotates = joint->type == JointType::Free || joint->type == JointType::Ball;
    struct Item {
      const char* attr;
      bool applies;
      const char* which;
    };
    const Item items[] = {{"rot", rotates, "free and ball"},
                          {"pos", joint->type == JointType::Free, "free"},
                          {"angle", joint->type == JointType::Pin, "pin"}};
    for (const Item& item : items) {
      if (!e->Attribute(item.attr)) continue;
      const bool store = type_known && item.applies;
      if (type_known && !item.applies)
        report(c, std::string("attribute '") + item.attr + "' applies to " + item.which +
                      " joints only (this is a " + type + ")");
      if (std::string(item.attr) == "angle") {
        const std::optional<double> angle = number(e, "angle", c);
        if (store && angle) joint->default_angle_rad = *angle;
      } else {
        const Vec3 v = vec3(e, item.attr, c, Vec3::Zero());
        if (store)
          (std::string(item.attr) == "rot" ? joint->default_rotation_rad
                                           : joint->default_position_m) = v;
      }
    }
  }

  VirtualLink parseVirtualLink(const XMLElement* e) {
    const Context c = contextOf(e);
    checkAttributes(e, c, {"name", "parent", "pos", "rot"});
    for (const XMLElement* x : children(e, c)) unknownChild(x, c, {}, "virtual_link");
    VirtualLink link;
    link.where = locate(e);
    link.name = attribute(e, "name");
    if (e->Attribute("parent")) link.parent = attribute(e, "parent");
    link.default_pose = framePose(e, c);
    return link;
  }

  AttachmentPoint parsePoint(const XMLElement* e, const Context& c, bool pose_dependent) {
    checkAttributes(e, c,
                    pose_dependent ? std::vector<std::string>{"body", "pos", "condition",
                                                              "condition_range"}
                                   : std::vector<std::string>{"body", "pos"});
    AttachmentPoint point;
    point.body = attribute(e, "body");
    point.position_m = requiredVec3(e, "pos", c);
    if (pose_dependent) {
      point.condition_coordinate = attribute(e, "condition");
      if (const auto range = numbers(e, "condition_range", c, {2})) {
        point.condition_min = (*range)[0];
        point.condition_max = (*range)[1];
      }
      if (point.condition_coordinate.empty() != !e->Attribute("condition_range"))
        report(c, "'condition' and 'condition_range' go together");
    }
    for (const XMLElement* x : children(e, c)) {
      if (!pose_dependent || std::string(x->Name()) != "moving") {
        unknownChild(x, c, pose_dependent ? std::vector<std::string>{"moving"}
                                          : std::vector<std::string>{},
                     "point");
        continue;
      }
      parseMoving(x, c, &point);
    }
    return point;
  }

  // <moving component="x|y|z" coordinate="c"> function </moving>
  void parseMoving(const XMLElement* e, const Context& owner, AttachmentPoint* point) {
    const Context c = subContext(owner, e, owner.prefix + "<moving>: ");
    checkAttributes(e, c, {"component", "coordinate"});
    const std::string component = attribute(e, "component");
    int k = -1;
    if (component == "x") k = 0;
    if (component == "y") k = 1;
    if (component == "z") k = 2;
    if (k < 0) {
      report(c, component.empty() ? std::string("missing attribute 'component' (x, y or z)")
                                  : "component '" + component + "' is not x, y or z");
    }
    const std::string coordinate = attribute(e, "coordinate");
    if (coordinate.empty()) report(c, "missing attribute 'coordinate'");
    int function_line = 0;
    std::optional<ScalarFunction> f;
    for (const XMLElement* child : children(e, c)) {
      if (!isFunctionTag(child->Name())) {
        unknownChild(child, c, functionTags(), "moving");
        continue;
      }
      if (once(child, c, &function_line)) f = parseFunction(child, c);
    }
    if (!function_line) report(c, "<moving> holds the function of its coordinate");
    if (k < 0 || !f || coordinate.empty()) return;
    if (!point->moving) point->moving.emplace();
    if (!point->moving->coordinate[k].empty()) {
      report(c, "component " + component + " moves twice");
      return;
    }
    point->moving->coordinate[k] = coordinate;
    point->moving->function[k] = *f;
  }

  WireWrap parseWireWrap(const XMLElement* e, const Context& c) {
    checkAttributes(e, c, {"surface", "range"});
    for (const XMLElement* x : children(e, c)) unknownChild(x, c, {}, "wrap");
    WireWrap wrap;
    wrap.surface = attribute(e, "surface");
    if (wrap.surface.empty()) report(c, "missing attribute 'surface'");
    if (const auto range = numbers(e, "range", c, {2})) {
      for (int k = 0; k < 2; ++k) {
        const double v = (*range)[k];
        if (v != std::floor(v) || v < -1 || v > 1e6) {
          report(c, "range: '" + shortestNumber(v) + "' is not a point index (0-based, or -1)");
          return wrap;
        }
      }
      wrap.range_begin = static_cast<int>((*range)[0]);
      wrap.range_end = static_cast<int>((*range)[1]);
    }
    return wrap;
  }

  WrapSurface parseWrapSurface(const XMLElement* e) {
    const Context c = contextOf(e);
    checkAttributes(e, c, {"name", "body", "shape", "dimensions", "pos", "rot", "quadrant"});
    for (const XMLElement* x : children(e, c)) unknownChild(x, c, {}, "wrap_surface");
    WrapSurface w;
    w.where = locate(e);
    w.name = attribute(e, "name");
    w.body = attribute(e, "body");
    const char* shape = e->Attribute("shape");
    bool shape_known = false;
    if (!shape)
      report(c, "missing attribute 'shape' (cylinder, sphere, ellipsoid or torus)");
    else if (!(shape_known = parseWrapShape(shape, &w.shape)))
      report(c, std::string("unknown shape '") + shape +
                    "' (expected cylinder, sphere, ellipsoid or torus)" +
                    didYouMean(shape, {"cylinder", "sphere", "ellipsoid", "torus"}));
    if (shape_known) {
      const int n = dimensionCountOf(w.shape);
      if (!e->Attribute("dimensions")) report(c, "missing attribute 'dimensions'");
      if (const auto d = numbers(e, "dimensions", c, {n}))
        for (int k = 0; k < n; ++k) w.dimensions_m[k] = (*d)[k];
    }
    w.pose = framePose(e, c);
    if (e->Attribute("quadrant")) w.quadrant = attribute(e, "quadrant");
    return w;
  }

  Wire parseWire(const XMLElement* e) {
    const Context c = contextOf(e);
    checkAttributes(
        e, c,
        {"name", "kind", "slack_length", "stiffness", "damping", "max_isometric_force", "muscle",
         "failure_load", "optimal_fiber_length", "tendon_slack_length", "pennation_angle",
         "max_contraction_velocity"});
    Wire wire;
    wire.where = locate(e);
    wire.name = attribute(e, "name");
    wire.muscle = attribute(e, "muscle");
    const char* kind = e->Attribute("kind");
    bool kind_known = false;
    if (!kind)
      report(c, "missing attribute 'kind' (muscle, tendon or ligament)");
    else if (!(kind_known = parseWireKind(kind, &wire.kind)))
      report(c, std::string("unknown wire kind '") + kind +
                    "' (expected muscle, tendon or ligament)" +
                    didYouMean(kind, {"muscle", "tendon", "ligament"}));
    if (!kind_known) wire.kind = wire.muscle.empty() ? WireKind::Muscle : WireKind::Tendon;
    wire.slack_length_m = number(e, "slack_length", c);
    wire.stiffness_N_per_m = number(e, "stiffness", c);
    wire.damping_Ns_per_m = number(e, "damping", c);
    wire.max_isometric_force_N = number(e, "max_isometric_force", c);
    wire.failure_load_N = number(e, "failure_load", c);
    wire.optimal_fiber_length_m = number(e, "optimal_fiber_length", c);
    wire.tendon_slack_length_m = number(e, "tendon_slack_length", c);
    wire.pennation_angle_rad = number(e, "pennation_angle", c);
    wire.max_contraction_velocity_per_s = number(e, "max_contraction_velocity", c);
    for (const XMLElement* child : children(e, c)) {
      const std::string tag = child->Name();
      if (tag == "point")
        wire.points.push_back(parsePoint(
            child, subContext(c, child, "point " + std::to_string(wire.points.size() + 1) + ": "),
            true));
      else if (tag == "wrap")
        wire.wraps.push_back(parseWireWrap(
            child, subContext(c, child, "wrap " + std::to_string(wire.wraps.size() + 1) + ": ")));
      else
        unknownChild(child, c, {"point", "wrap"}, "wire");
    }
    return wire;
  }

  Cartilage parseCartilage(const XMLElement* e, size_t index) {
    const Context c = contextOf(e);
    checkAttributes(e, c,
                    {"name", "stiffness", "damping", "contact_area", "rest_length", "failure_load"});
    Cartilage cartilage;
    cartilage.where = locate(e);
    cartilage.name = attribute(e, "name");
    // stiffness and damping may come from <defaults kind="cartilage"> (applied at the end,
    // since <defaults> may follow); placeholders keep validate() quiet meanwhile.
    cartilage.stiffness_N_per_m = number(e, "stiffness", c).value_or(1.0);
    cartilage.damping_Ns_per_m = number(e, "damping", c).value_or(0.0);
    if (!e->Attribute("stiffness")) missing_stiffness_.push_back(index);
    if (!e->Attribute("damping")) missing_damping_.push_back(index);
    cartilage.contact_area_m2 = requiredNumber(e, "contact_area", c, 1.0);
    cartilage.rest_length_m = number(e, "rest_length", c);
    cartilage.failure_load_N = number(e, "failure_load", c);
    int count = 0;
    for (const XMLElement* child : children(e, c)) {
      if (std::string(child->Name()) != "point") {
        unknownChild(child, c, {"point"}, "cartilage");
        continue;
      }
      const AttachmentPoint p =
          parsePoint(child, subContext(c, child, "point " + std::to_string(count + 1) + ": "),
                     false);
      if (count == 0) cartilage.a = p;
      if (count == 1) cartilage.b = p;
      ++count;
    }
    if (count != 2)
      report(c, "has " + std::to_string(count) + (count == 1 ? " point" : " points") +
                    "; a cartilage has exactly 2");
    hints_.cartilage_point_count.push_back(count);
    return cartilage;
  }

  void applyCartilageDefaults(Model* model) {
    const KindDefaults& d = model->cartilage_defaults;
    for (size_t i : missing_stiffness_) {
      Cartilage& cart = model->cartilages[i];
      if (d.stiffness_N_per_m)
        cart.stiffness_N_per_m = *d.stiffness_N_per_m;
      else
        report(Context{cart.where.line, "cartilage", cart.name, ""},
               "missing attribute 'stiffness' (and no <defaults kind=\"cartilage\"> gives one)");
    }
    for (size_t i : missing_damping_)
      if (d.damping_Ns_per_m) model->cartilages[i].damping_Ns_per_m = *d.damping_Ns_per_m;
  }

  Marker parseMarker(const XMLElement* e) {
    const Context c = contextOf(e);
    checkAttributes(e, c, {"name", "body", "pos", "weight"});
    for (const XMLElement* x : children(e, c)) unknownChild(x, c, {}, "marker");
    Marker marker;
    marker.where = locate(e);
    marker.name = attribute(e, "name");
    marker.body = attribute(e, "body");
    marker.position_m = requiredVec3(e, "pos", c);
    marker.weight = number(e, "weight", c).value_or(1.0);
    return marker;
  }

  ContactPoint parseContactPoint(const XMLElement* e) {
    const Context c = contextOf(e);
    checkAttributes(e, c, {"name", "body", "pos"});
    for (const XMLElement* x : children(e, c)) unknownChild(x, c, {}, "contact_point");
    ContactPoint point;
    point.where = locate(e);
    point.name = attribute(e, "name");
    point.body = attribute(e, "body");
    point.position_m = requiredVec3(e, "pos", c);
    return point;
  }

  // An angle number attribute (1, 2, 3 in the file; 0, 1, 2 returned); -1 if bad (reported).
  int angleIndex(const XMLElement* e, const char* attr, const Context& c) {
    if (!e->Attribute(attr)) {
      report(c, std::string("missing attribute '") + attr +
                    "' (1, 2 or 3: the angle's place in the sequence)");
      return -1;
    }
    const std::optional<double> v = number(e, attr, c);
    if (!v) return -1;
    if (*v != 1 && *v != 2 && *v != 3) {
      report(c, std::string("attribute '") + attr + "': " + e->Attribute(attr) +
                    " is not 1, 2 or 3 (the angle's place in the sequence)");
      return -1;
    }
    return static_cast<int>(*v) - 1;
  }

  JointLimit parseJointLimit(const XMLElement* e) {
    Context c = contextOf(e);
    c.name = attribute(e, "joint");
    checkAttributes(e, c, {"joint", "sequence", "source"});
    JointLimit limit;
    limit.where = locate(e);
    limit.joint = attribute(e, "joint");
    if (!e->Attribute("sequence"))
      report(c, "missing attribute 'sequence' (e.g. \"ZXY\": three of X, Y, Z)");
    else
      limit.sequence = attribute(e, "sequence");
    limit.source = attribute(e, "source");
    int ranges = 0, couplings = 0;
    for (const XMLElement* child : children(e, c)) {
      const std::string tag = child->Name();
      if (tag == "angle") {
        const Context ac = subContext(c, child, "angle " + std::to_string(++ranges) + ": ");
        checkAttributes(child, ac, {"n", "name", "min", "max"});
        for (const XMLElement* x : children(child, ac)) unknownChild(x, ac, {}, "angle");
        JointAngleRange r;
        r.angle = angleIndex(child, "n", ac);
        r.name = attribute(child, "name");
        r.min_rad = number(child, "min", ac).value_or(r.min_rad);
        r.max_rad = number(child, "max", ac).value_or(r.max_rad);
        if (r.angle >= 0) limit.ranges.push_back(r);
      } else if (tag == "coupled") {
        const Context cc = subContext(c, child, "coupled " + std::to_string(++couplings) + ": ");
        checkAttributes(child, cc, {"angle", "by"});
        JointAngleCoupling k;
        k.angle = angleIndex(child, "angle", cc);
        k.by = angleIndex(child, "by", cc);
        int points = 0;
        for (const XMLElement* x : children(child, cc)) {
          if (std::string(x->Name()) != "point") {
            unknownChild(x, cc, {"point"}, "coupled");
            continue;
          }
          const Context pc = subContext(c, x,
                                        "coupled " + std::to_string(couplings) + ", point " +
                                            std::to_string(++points) + ": ");
          checkAttributes(x, pc, {"by", "min", "max"});
          for (const XMLElement* y : children(x, pc)) unknownChild(y, pc, {}, "point");
          const double nan = std::numeric_limits<double>::quiet_NaN();
          const double by = requiredNumber(x, "by", pc, nan);
          const double lo = requiredNumber(x, "min", pc, nan);
          const double hi = requiredNumber(x, "max", pc, nan);
          if (std::isnan(by) || std::isnan(lo) || std::isnan(hi)) continue;  // reported
          k.by_rad.push_back(by);
          k.min_rad.push_back(lo);
          k.max_rad.push_back(hi);
        }
        if (points == 0) report(cc, "has no <point> (by, min, max)");
        if (k.angle >= 0 && k.by >= 0 && !k.by_rad.empty()) limit.couplings.push_back(k);
      } else {
        unknownChild(child, c, {"angle", "coupled"}, "joint_limit");
      }
    }
    return limit;
  }

  std::string label_;
  ParseHints hints_;
  std::vector<size_t> missing_stiffness_, missing_damping_;
};

void throwIfAny(std::vector<Diagnostic> problems) {
  if (problems.empty()) return;
  std::stable_sort(problems.begin(), problems.end(),
                   [](const Diagnostic& a, const Diagnostic& b) { return a.line < b.line; });
  throw InputError(std::move(problems));
}

// ---------------------------------------------------------------------------------------
// Writer

class Writer {
 public:
  std::string write(const Model& m) {
    printer_.PushHeader(false, true);
    printer_.OpenElement("somato_model");
    printer_.PushAttribute("version", std::to_string(m.format_version).c_str());
    attr("name", m.name);
    attr("gravity", exactVector(m.gravity_m_per_s2));
    if (!m.description.empty()) {
      printer_.OpenElement("description");
      printer_.PushText(m.description.c_str());
      printer_.CloseElement();
    }
    for (int kind = 0; kind < 4; ++kind) {
      const KindDefaults& d = defaultsOf(m, kind);
      if (!d.stiffness_N_per_m && !d.damping_Ns_per_m && !d.failure_load_N) continue;
      printer_.OpenElement("defaults");
      attr("kind", kDefaultKinds[kind]);
      optionalNumber("stiffness", d.stiffness_N_per_m);
      optionalNumber("damping", d.damping_Ns_per_m);
      optionalNumber("failure_load", d.failure_load_N);
      printer_.CloseElement();
    }
    for (const Body& b : m.bodies) body(b);
    for (const Joint& j : m.joints) joint(j);
    for (const VirtualLink& v : m.virtual_links) {
      printer_.OpenElement("virtual_link");
      attr("name", v.name);
      attr("parent", v.parent);
      pose(v.default_pose);
      printer_.CloseElement();
    }
    for (const WrapSurface& w : m.wrap_surfaces) {
      printer_.OpenElement("wrap_surface");
      attr("name", w.name);
      attr("body", w.body);
      attr("shape", toString(w.shape));
      std::string dims;
      for (int k = 0; k < dimensionCountOf(w.shape); ++k)
        dims += (k == 0 ? "" : " ") + exactNumber(w.dimensions_m[k]);
      attr("dimensions", dims);
      pose(w.pose);
      if (w.quadrant != "all") attr("quadrant", w.quadrant);
      printer_.CloseElement();
    }
    for (const Wire& w : m.wires) wire(w);
    for (const Cartilage& c : m.cartilages) cartilage(c);
    for (const Marker& k : m.markers) {
      printer_.OpenElement("marker");
      attr("name", k.name);
      attr("body", k.body);
      attr("pos", exactVector(k.position_m));
      attr("weight", exactNumber(k.weight));
      printer_.CloseElement();
    }
    for (const FixedBody& f : m.fixed_bodies) {
      printer_.OpenElement("fixed");
      attr("body", f.body);
      printer_.CloseElement();
    }
    for (const JointLimit& l : m.joint_limits) jointLimit(l);
    for (const ContactPoint& p : m.contact_points) {
      printer_.OpenElement("contact_point");
      attr("name", p.name);
      attr("body", p.body);
      attr("pos", exactVector(p.position_m));
      printer_.CloseElement();
    }
    printer_.CloseElement();
    return printer_.CStr();
  }

 private:
  void attr(const char* name, const std::string& value) {
    printer_.PushAttribute(name, value.c_str());
  }
  void optionalNumber(const char* name, const std::optional<double>& value) {
    if (value) attr(name, exactNumber(*value));
  }
  void pose(const FramePose& p) {
    attr("pos", exactVector(p.position_m));
    attr("rot", exactVector(p.rotation_rad));
  }
  void point(const AttachmentPoint& p) {
    printer_.OpenElement("point");
    attr("body", p.body);
    attr("pos", exactVector(p.position_m));
    if (!p.condition_coordinate.empty()) {
      attr("condition", p.condition_coordinate);
      attr("condition_range", exactNumber(p.condition_min) + " " + exactNumber(p.condition_max));
    }
    if (p.moving) {
      for (int k = 0; k < 3; ++k) {
        if (p.moving->coordinate[k].empty()) continue;
        printer_.OpenElement("moving");
        attr("component", std::string(1, "xyz"[k]));
        attr("coordinate", p.moving->coordinate[k]);
        function(p.moving->function[k]);
        printer_.CloseElement();
      }
    }
    printer_.CloseElement();
  }

  static std::string exactNumbers(const std::vector<double>& values) {
    std::string text;
    for (double v : values) text += (text.empty() ? "" : " ") + exactNumber(v);
    return text;
  }

  void function(const ScalarFunction& f) {
    printer_.OpenElement(toString(f.kind()));
    const std::vector<double>& k = f.coefficients();
    switch (f.kind()) {
      case ScalarFunction::Kind::Constant:
        attr("value", exactNumber(k[0]));
        break;
      case ScalarFunction::Kind::Linear:
        attr("slope", exactNumber(k[0]));
        attr("intercept", exactNumber(k[1]));
        break;
      case ScalarFunction::Kind::Polynomial:
        attr("coefficients", exactNumbers(k));
        break;
      default:
        attr("x", exactNumbers(f.x()));
        attr("y", exactNumbers(f.y()));
    }
    if (f.scale() != 1) attr("scale", exactNumber(f.scale()));
    if (f.inner()) {
      printer_.OpenElement("of");
      function(*f.inner());
      printer_.CloseElement();
    }
    printer_.CloseElement();
  }

  void transformAxis(const char* tag, const TransformAxis& a) {
    printer_.OpenElement(tag);
    attr("axis", exactVector(a.axis));
    if (!a.coordinate.empty()) attr("coordinate", a.coordinate);
    function(a.function);
    printer_.CloseElement();
  }

  void customJoint(const Joint& j) {
    for (const JointCoordinate& q : j.coordinates) {
      printer_.OpenElement("coordinate");
      attr("name", q.name);
      attr("rotational", q.rotational ? "true" : "false");
      attr("default", exactNumber(q.default_value));
      if (std::isfinite(q.min)) attr("min", exactNumber(q.min));
      if (std::isfinite(q.max)) attr("max", exactNumber(q.max));
      if (q.clamped) attr("clamped", "true");
      printer_.CloseElement();
    }
    for (const TransformAxis& a : j.rotations) transformAxis("rotation", a);
    for (const TransformAxis& a : j.translations) transformAxis("translation", a);
  }

  void body(const Body& b) {
    printer_.OpenElement("body");
    attr("name", b.name);
    if (!b.region.empty()) attr("region", b.region);
    attr("mass", exactNumber(b.mass_kg));
    attr("com", exactVector(b.com_B_m));
    std::string inertia;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        inertia += (inertia.empty() ? "" : (c == 0 ? "  " : " ")) +
                   exactNumber(b.inertia_com_B_kgm2(r, c));
    attr("inertia", inertia);
    for (const std::string& bone : b.bones) {
      printer_.OpenElement("bone");
      attr("name", bone);
      printer_.CloseElement();
    }
    for (const Geometry& g : b.geometry) {
      printer_.OpenElement("geometry");
      attr("shape", toString(g.shape));
      std::string size;
      for (int k = 0; k < sizeCountOf(g.shape); ++k)
        size += (k == 0 ? "" : " ") + exactNumber(g.size_m(k));
      attr("size", size);
      pose(g.pose);
      printer_.CloseElement();
    }
    printer_.CloseElement();
  }

  void joint(const Joint& j) {
    printer_.OpenElement("joint");
    attr("name", j.name);
    attr("type", toString(j.type));
    attr("parent", j.parent);
    attr("child", j.child);
    if (j.type == JointType::Pin) attr("axis", exactVector(j.axis));
    printer_.OpenElement("parent_frame");
    pose(j.parent_frame);
    printer_.CloseElement();
    printer_.OpenElement("child_frame");
    pose(j.child_frame);
    printer_.CloseElement();
    if (j.type == JointType::Custom) customJoint(j);
    if (j.type != JointType::Weld && j.type != JointType::Custom) {
      printer_.OpenElement("default");
      if (j.type == JointType::Free || j.type == JointType::Ball)
        attr("rot", exactVector(j.default_rotation_rad));
      if (j.type == JointType::Free) attr("pos", exactVector(j.default_position_m));
      if (j.type == JointType::Pin) attr("angle", exactNumber(j.default_angle_rad));
      printer_.CloseElement();
    }
    for (const CoordinateRange& r : j.ranges) {
      printer_.OpenElement("range");
      attr("coord", r.coordinate);
      attr("min", exactNumber(r.min));
      attr("max", exactNumber(r.max));
      printer_.CloseElement();
    }
    printer_.CloseElement();
  }

  void jointLimit(const JointLimit& l) {
    printer_.OpenElement("joint_limit");
    attr("joint", l.joint);
    attr("sequence", l.sequence);
    if (!l.source.empty()) attr("source", l.source);
    for (const JointAngleRange& r : l.ranges) {
      printer_.OpenElement("angle");
      attr("n", std::to_string(r.angle + 1));
      if (!r.name.empty()) attr("name", r.name);
      if (std::isfinite(r.min_rad)) attr("min", exactNumber(r.min_rad));
      if (std::isfinite(r.max_rad)) attr("max", exactNumber(r.max_rad));
      printer_.CloseElement();
    }
    for (const JointAngleCoupling& k : l.couplings) {
      printer_.OpenElement("coupled");
      attr("angle", std::to_string(k.angle + 1));
      attr("by", std::to_string(k.by + 1));
      for (size_t i = 0; i < k.by_rad.size(); ++i) {
        printer_.OpenElement("point");
        attr("by", exactNumber(k.by_rad[i]));
        attr("min", exactNumber(k.min_rad[i]));
        attr("max", exactNumber(k.max_rad[i]));
        printer_.CloseElement();
      }
      printer_.CloseElement();
    }
    printer_.CloseElement();
  }

  void wire(const Wire& w) {
    printer_.OpenElement("wire");
    attr("name", w.name);
    attr("kind", toString(w.kind));
    optionalNumber("slack_length", w.slack_length_m);
    optionalNumber("stiffness", w.stiffness_N_per_m);
    optionalNumber("damping", w.damping_Ns_per_m);
    optionalNumber("max_isometric_force", w.max_isometric_force_N);
    optionalNumber("failure_load", w.failure_load_N);
    optionalNumber("optimal_fiber_length", w.optimal_fiber_length_m);
    optionalNumber("tendon_slack_length", w.tendon_slack_length_m);
    optionalNumber("pennation_angle", w.pennation_angle_rad);
    optionalNumber("max_contraction_velocity", w.max_contraction_velocity_per_s);
    if (!w.muscle.empty()) attr("muscle", w.muscle);
    for (const AttachmentPoint& p : w.points) point(p);
    for (const WireWrap& r : w.wraps) {
      printer_.OpenElement("wrap");
      attr("surface", r.surface);
      if (r.range_begin != -1 || r.range_end != -1)
        attr("range", std::to_string(r.range_begin) + " " + std::to_string(r.range_end));
      printer_.CloseElement();
    }
    printer_.CloseElement();
  }

  void cartilage(const Cartilage& c) {
    printer_.OpenElement("cartilage");
    attr("name", c.name);
    attr("stiffness", exactNumber(c.stiffness_N_per_m));
    attr("damping", exactNumber(c.damping_Ns_per_m));
    attr("contact_area", exactNumber(c.contact_area_m2));
    optionalNumber("rest_length", c.rest_length_m);
    optionalNumber("failure_load", c.failure_load_N);
    point(c.a);
    point(c.b);
    printer_.CloseElement();
  }

  tinyxml2::XMLPrinter printer_;
};

}  // namespace

// ---------------------------------------------------------------------------------------

Model parseModel(const std::string& xml, const std::string& file_label) {
  tinyxml2::XMLDocument doc(true, tinyxml2::PRESERVE_WHITESPACE);
  doc.Parse(xml.data(), xml.size());
  if (doc.Error())
    throw InputError({Diagnostic{file_label, doc.ErrorLineNum(), "", "", describeXmlError(doc)}});

  // The document holds exactly one element, <somato_model>, besides comments and the
  // declaration.
  const XMLElement* root = nullptr;
  std::vector<Diagnostic> problems;
  for (const XMLNode* node = doc.FirstChild(); node; node = node->NextSibling()) {
    if (const XMLElement* e = node->ToElement()) {
      if (!root)
        root = e;
      else
        problems.push_back(Diagnostic{file_label, e->GetLineNum(), e->Name(), "",
                                      "a model file has a single root element"});
    } else if (node->ToText()) {
      problems.push_back(Diagnostic{file_label, node->GetLineNum(), "", "",
                                    "unexpected text outside the root element"});
    }
  }
  if (!root) {
    problems.push_back(Diagnostic{file_label, 0, "", "", "no root element <somato_model>"});
    throwIfAny(std::move(problems));
  }
  if (std::string(root->Name()) != "somato_model") {
    problems.push_back(Diagnostic{
        file_label, root->GetLineNum(), root->Name(), "",
        std::string("the root element must be <somato_model>, not <") + root->Name() + ">"});
    throwIfAny(std::move(problems));
  }

  Parser parser(file_label);
  Model model = parser.parse(root);
  problems.insert(problems.end(), parser.problems.begin(), parser.problems.end());
  std::vector<Diagnostic> rules = Validator(model, &parser.hints()).run();
  problems.insert(problems.end(), rules.begin(), rules.end());
  throwIfAny(std::move(problems));
  return model;
}

Model loadModel(const std::string& path) {
  Model model = parseModel(readInputFile(path, "model file"), path);
  model.source_file = path;
  return model;
}

std::vector<Diagnostic> validate(const Model& model) { return Validator(model, nullptr).run(); }

std::string writeModel(const Model& model) { return Writer().write(model); }

void saveModel(const Model& model, const std::string& path) {
  writeFileAtomically(path, writeModel(model));
}

}  // namespace somato
