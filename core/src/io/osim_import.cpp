// Importing OpenSim models (somato/core/io/osim_import.h, docs/opensim.md).
//
// Three passes over the document:
//   1. collect: bodies (and ground), the frames a 4.x file declares (PhysicalOffsetFrames in
//      joints, bodies and the ComponentSet, by component path) and the joints with their
//      parent and child frames resolved to "a body and a pose in it" (Place);
//   2. merge: massless bodies welded to ground become part of ground (optional);
//   3. build: bodies, joints (every jointed type as a custom joint with OpenSim's coordinate
//      names), markers, wrap surfaces and wires, every attachment mapped through the merges;
//      then coordinate couplers and locked coordinates are baked into the functions that use
//      them, joints left without coordinates become welds, and bodies get the mass and
//      inertia somato requires.
// Poses: X_AB is frame B in frame A (R_AB, p_AB); OpenSim orientations are body-fixed X-Y-Z
// angles, R = Rx(a) Ry(b) Rz(c).
#include "io/xml_error.h"
#include <somato/core/io/files.h>
#include <somato/core/io/osim_import.h>

#include <somato/core/io/table.h>
#include <somato/core/io/text.h>
#include <somato/core/model/model_xml.h>

#include <tinyxml2.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>

namespace somato {

// Named (not anonymous): core is a unity build, and its other files' helpers must not meet these.
namespace osim_import_detail {

using tinyxml2::XMLElement;

constexpr const char* kGround = "ground";
const char* const kAxisNames[6] = {"rotation1",    "rotation2",    "rotation3",
                                   "translation1", "translation2", "translation3"};

// A rigid transform X_AB (R_AB, p_AB).
using Pose = Eigen::Isometry3d;

Pose makePose(const Mat3& R, const Vec3& p) {
  Pose X = Pose::Identity();
  X.linear() = R;
  X.translation() = p;
  return X;
}

FramePose framePoseOf(const Pose& X) { return {X.translation(), vectorFromRotation(X.linear())}; }

Mat3 bodyFixedXYZ(const Vec3& a) {
  return (Eigen::AngleAxisd(a.x(), Vec3::UnitX()) * Eigen::AngleAxisd(a.y(), Vec3::UnitY()) *
          Eigen::AngleAxisd(a.z(), Vec3::UnitZ()))
      .toRotationMatrix();
}

// Where something is attached: a body of the file (or "ground") and a frame's pose in it.
struct Place {
  std::string body;
  Pose X = Pose::Identity();
};

std::string nameOf(const XMLElement* e) {
  const char* n = e ? e->Attribute("name") : nullptr;
  return n ? n : "";
}

const XMLElement* child(const XMLElement* e, const char* tag) {
  return e ? e->FirstChildElement(tag) : nullptr;
}

// The first of several alternative child tags that is present.
const XMLElement* childOf(const XMLElement* e, std::initializer_list<const char*> tags) {
  for (const char* t : tags)
    if (const XMLElement* c = child(e, t)) return c;
  return nullptr;
}

std::string textOf(const XMLElement* e) {
  const char* t = e ? e->GetText() : nullptr;
  return t ? std::string(text::trim(t)) : std::string();
}

bool is(const XMLElement* e, const char* tag) { return std::strcmp(e->Name(), tag) == 0; }

// The objects of an OpenSim set (<XSet><objects>...</objects></XSet>).
std::vector<const XMLElement*> objectsOf(const XMLElement* set) {
  std::vector<const XMLElement*> out;
  const XMLElement* objects = child(set, "objects");
  for (const XMLElement* o = objects ? objects->FirstChildElement() : nullptr; o;
       o = o->NextSiblingElement())
    out.push_back(o);
  return out;
}

// A component path resolved against the path of the component that holds the reference:
// "/bodyset/femur_r" stays; "../femur_offset" from "/jointset/hip_r/x" is
// "/jointset/hip_r/femur_offset".
std::string normalizePath(const std::string& ref, const std::string& from) {
  std::vector<std::string> parts;
  if (ref.empty() || ref[0] != '/') parts = text::splitNonEmpty(from, '/');
  for (const std::string& s : text::splitNonEmpty(ref, '/')) {
    if (s == ".") continue;
    if (s == "..") {
      if (!parts.empty()) parts.pop_back();
      continue;
    }
    parts.push_back(s);
  }
  std::string out;
  for (const std::string& s : parts) out += "/" + s;
  return out.empty() ? "/" : out;
}

std::string lastComponent(const std::string& path) {
  const std::vector<std::string> parts = text::splitNonEmpty(path, '/');
  return parts.empty() ? path : parts.back();
}

// f + c, keeping f's kind, scale and composition (a moving point's function on an offset frame).
ScalarFunction shifted(const ScalarFunction& f, double c) {
  if (c == 0) return f;
  const double s = f.scale();
  if (s == 0) return ScalarFunction::constant(c);
  const double d = c / s;
  ScalarFunction g;
  std::vector<double> k = f.coefficients();
  std::vector<double> y = f.y();
  for (double& v : y) v += d;
  switch (f.kind()) {
    case ScalarFunction::Kind::Constant:
      g = ScalarFunction::constant(k[0] + d);
      break;
    case ScalarFunction::Kind::Linear:
      g = ScalarFunction::linear(k[0], k[1] + d);
      break;
    case ScalarFunction::Kind::Polynomial:
      k.back() += d;
      g = ScalarFunction::polynomial(k);
      break;
    case ScalarFunction::Kind::PiecewiseLinear:
      g = ScalarFunction::piecewiseLinear(f.x(), y);
      break;
    case ScalarFunction::Kind::NaturalCubicSpline:
      g = ScalarFunction::naturalCubicSpline(f.x(), y);
      break;
    case ScalarFunction::Kind::SimmSpline:
      g = ScalarFunction::simmSpline(f.x(), y);
      break;
  }
  if (s != 1) g = g.scaled(s);
  return f.inner() ? g.composed(*f.inner()) : g;
}

bool isLinearUnitSlope(const ScalarFunction& f) {
  return f.kind() == ScalarFunction::Kind::Linear && !f.inner() &&
         std::abs(f.coefficients()[0] * f.scale()) == 1;
}

// A coordinate as read, with what the model's JointCoordinate cannot hold.
struct CoordSpec {
  JointCoordinate c;
  bool locked = false;
  std::string motion_type;  // 3.x files: rotational, translational, coupled
  const XMLElement* e = nullptr;
};

// A joint as collected in pass 1.
struct RawJoint {
  const XMLElement* e = nullptr;
  Place parent, child;
  std::vector<const XMLElement*> coordinates;
};

struct RawBody {
  const XMLElement* e = nullptr;
  Body body;
};

// A declared PhysicalOffsetFrame (4.x).
struct FrameDecl {
  const XMLElement* e = nullptr;
  std::string parent_ref;     // its socket_parent
  Pose X = Pose::Identity();  // X_PF: the frame in its parent frame
};

// Where a coordinate lives in the model being built.
struct CoordRef {
  int joint = -1;
  const XMLElement* e = nullptr;
  bool locked = false;
};

// An attachment point of a wire with the elements it came from (for messages).
struct PointRef {
  int wire = -1;
  size_t point = 0;
  const XMLElement* e = nullptr;
};

const std::set<std::string>& muscleClasses() {
  static const std::set<std::string> s = {"Thelen2003Muscle",
                                          "Thelen2003Muscle_Deprecated",
                                          "Millard2012EquilibriumMuscle",
                                          "Millard2012AccelerationMuscle",
                                          "RigidTendonMuscle",
                                          "DeGrooteFregly2016Muscle",
                                          "Schutte1993Muscle",
                                          "Schutte1993Muscle_Deprecated",
                                          "Delp1990Muscle",
                                          "Delp1990Muscle_Deprecated"};
  return s;
}

class Importer {
 public:
  Importer(std::string label, const OsimImportOptions& options)
      : label_(std::move(label)), options_(options) {}

  OsimImport run(const XMLElement* root) {
    OsimImport out;
    if (!readVersion(root)) return out;
    const XMLElement* m = child(root, "Model");
    if (!m) {
      error(root, root, "no <Model> element");
      return out;
    }
    out.version = version_;
    readHeader(m);
    collectBodies(m);
    if (version_ >= 40000) {
      collectFrames(m);
      collectJoints4(m);
    } else {
      collectJoints3(m);
    }
    if (options_.merge_massless_ground_welds) findMerges();
    buildBodies();
    buildJoints();
    buildWrapSurfaces();
    buildMarkers(child(m, "MarkerSet"));
    buildForces(child(m, "ForceSet"));
    buildConstraints(child(m, "ConstraintSet"));
    bakeLockedCoordinates();
    foldFixedJoints();
    reportOtherSets(m);
    fixMassProperties();
    if (errors_.empty())
      for (Diagnostic& d : validate(model_)) errors_.push_back(std::move(d));
    out.model = std::move(model_);
    out.warnings = std::move(warnings_);
    return out;
  }

  std::vector<Diagnostic> errors_;

 private:
  // ---- messages

  void error(const XMLElement* at, const XMLElement* owner, std::string message) {
    errors_.push_back(Diagnostic{label_, at ? at->GetLineNum() : 0, owner ? owner->Name() : "",
                                 nameOf(owner), std::move(message)});
  }
  void warn(const XMLElement* owner, std::string message, const XMLElement* at = nullptr) {
    if (!at) at = owner;
    warnings_.push_back(Diagnostic{label_, at ? at->GetLineNum() : 0, owner ? owner->Name() : "",
                                   nameOf(owner), std::move(message)});
  }
  SourceLocation where(const XMLElement* e) const { return {label_, e ? e->GetLineNum() : 0}; }

  // ---- values

  // The whitespace-separated numbers of `e` (a child of `owner`); count < 0: any number >= 1.
  bool numbers(const XMLElement* e, const XMLElement* owner, int count, std::vector<double>* out) {
    out->clear();
    const std::string t = textOf(e);
    for (std::string_view field : text::splitWhitespace(t)) {
      double v = 0;
      if (!parseDouble(std::string(field), v) || !std::isfinite(v)) {
        error(e, owner,
              "<" + std::string(e->Name()) + ">: '" + std::string(field) +
                  "' is not a finite number");
        return false;
      }
      out->push_back(v);
    }
    if ((count >= 0 && static_cast<int>(out->size()) != count) || (count < 0 && out->empty())) {
      error(e, owner,
            "<" + std::string(e->Name()) + "> has " + std::to_string(out->size()) +
                " number(s), expected " + (count >= 0 ? std::to_string(count) : "at least 1"));
      return false;
    }
    return true;
  }
  double scalar(const XMLElement* owner, const char* tag, double fallback, bool* found = nullptr) {
    const XMLElement* e = child(owner, tag);
    if (found) *found = e != nullptr;
    std::vector<double> v;
    return e && numbers(e, owner, 1, &v) ? v[0] : fallback;
  }
  Vec3 vector3(const XMLElement* e, const XMLElement* owner, const Vec3& fallback) {
    std::vector<double> v;
    return e && numbers(e, owner, 3, &v) ? Vec3(v[0], v[1], v[2]) : fallback;
  }
  Vec3 vector3(const XMLElement* owner, const char* tag, const Vec3& fallback = Vec3::Zero()) {
    return vector3(child(owner, tag), owner, fallback);
  }
  bool flag(const XMLElement* owner, const char* tag, bool fallback) {
    const XMLElement* e = child(owner, tag);
    if (!e) return fallback;
    const std::string t = text::lower(textOf(e));
    if (t == "true" || t == "1") return true;
    if (t == "false" || t == "0") return false;
    error(e, owner, "<" + std::string(tag) + ">: '" + textOf(e) + "' is not true or false");
    return fallback;
  }

  // ---- functions

  // The function element of property `tag` of `owner`: the child of <tag> (3.x, and 4.x
  // property wrappers) or a child element named `tag` (4.x: <SimmSpline name="function">).
  static const XMLElement* functionElement(const XMLElement* owner, const char* tag) {
    for (const XMLElement* c = owner ? owner->FirstChildElement() : nullptr; c;
         c = c->NextSiblingElement()) {
      if (is(c, tag)) return c->FirstChildElement();
      if (nameOf(c) == tag) return c;
    }
    return nullptr;
  }

  std::optional<ScalarFunction> function(const XMLElement* f, const XMLElement* owner) {
    std::vector<double> a, b;
    const std::string kind = f->Name();
    try {
      if (kind == "Constant") {
        const XMLElement* v = child(f, "value");
        if (!v) return ScalarFunction::constant(0);
        if (!numbers(v, owner, 1, &a)) return std::nullopt;
        return ScalarFunction::constant(a[0]);
      }
      if (kind == "LinearFunction") {
        const XMLElement* c = child(f, "coefficients");
        if (!c) return ScalarFunction::linear(1, 0);
        if (!numbers(c, owner, 2, &a)) return std::nullopt;
        return ScalarFunction::linear(a[0], a[1]);
      }
      if (kind == "PolynomialFunction") {
        const XMLElement* c = child(f, "coefficients");
        if (!c) return ScalarFunction::polynomial({1, 0});
        if (!numbers(c, owner, -1, &a)) return std::nullopt;
        return ScalarFunction::polynomial(a);
      }
      if (kind == "SimmSpline" || kind == "NaturalCubicSpline" ||
          kind == "PiecewiseLinearFunction") {
        const XMLElement* x = child(f, "x");
        const XMLElement* y = child(f, "y");
        if (!x || !y) {
          error(f, owner, "<" + kind + "> needs <x> and <y>");
          return std::nullopt;
        }
        if (!numbers(x, owner, -1, &a) || !numbers(y, owner, static_cast<int>(a.size()), &b))
          return std::nullopt;
        if (kind == "SimmSpline") return ScalarFunction::simmSpline(a, b);
        if (kind == "NaturalCubicSpline") return ScalarFunction::naturalCubicSpline(a, b);
        return ScalarFunction::piecewiseLinear(a, b);
      }
      if (kind == "MultiplierFunction") {
        const XMLElement* inner = functionElement(f, "function");
        if (!inner) {
          error(f, owner, "<MultiplierFunction> has no <function>");
          return std::nullopt;
        }
        std::optional<ScalarFunction> g = function(inner, owner);
        if (!g) return std::nullopt;
        const double s = scalar(f, "scale", 1);
        return s == 1 ? *g : g->scaled(s);
      }
    } catch (const std::invalid_argument& e) {
      error(f, owner, "<" + kind + ">: " + e.what());
      return std::nullopt;
    }
    error(f, owner,
          "unsupported function class '" + kind +
              "' (imported: Constant, LinearFunction, PolynomialFunction, SimmSpline, "
              "NaturalCubicSpline, PiecewiseLinearFunction, MultiplierFunction)");
    return std::nullopt;
  }

  // ---- pass 1: collect

  bool readVersion(const XMLElement* root) {
    if (!is(root, "OpenSimDocument")) {
      error(root, root,
            "not an OpenSim model file: the root element is <" + std::string(root->Name()) +
                ">, not <OpenSimDocument>");
      return false;
    }
    const char* v = root->Attribute("Version");
    double value = 0;
    if (!v || !parseDouble(std::string(text::trim(v)), value) || value != std::floor(value)) {
      error(root, root,
            v ? "Version '" + std::string(v) + "' is not an integer"
              : "no Version attribute (OpenSim files say e.g. Version=\"40000\")");
      return false;
    }
    version_ = static_cast<int>(value);
    if (version_ < 20300 || version_ >= 50000) {
      error(root, root,
            "unsupported OpenSim file Version " + std::to_string(version_) +
                " (imported: 20300 to 49999, OpenSim 2.3 to 4.x)");
      return false;
    }
    return true;
  }

  void readHeader(const XMLElement* m) {
    model_.name = nameOf(m);
    if (model_.name.empty()) model_.name = "opensim_model";
    model_.description = "Imported from the OpenSim model '" + nameOf(m) + "' (file Version " +
                         std::to_string(version_) + ").";
    const std::string credits = textOf(child(m, "credits"));
    if (!credits.empty()) model_.description += " Credits: " + credits;
    model_.gravity_m_per_s2 = vector3(m, "gravity", Vec3(0, -9.80665, 0));
    const std::string length = text::lower(textOf(child(m, "length_units")));
    if (!length.empty() && length != "meters" && length != "meter" && length != "m")
      error(child(m, "length_units"), m, "length_units '" + length + "': only meters are imported");
    const std::string force = text::lower(textOf(child(m, "force_units")));
    if (!force.empty() && force != "n" && force != "newtons" && force != "newton")
      error(child(m, "force_units"), m, "force_units '" + force + "': only N are imported");
  }

  Body readBody(const XMLElement* e) {
    Body b;
    b.name = nameOf(e);
    b.where = where(e);
    b.mass_kg = scalar(e, "mass", 0);
    b.com_B_m = vector3(e, "mass_center");
    Mat3& I = b.inertia_com_B_kgm2;
    if (const XMLElement* in = child(e, "inertia")) {  // 4.x: xx yy zz xy xz yz
      std::vector<double> v;
      if (numbers(in, e, 6, &v)) I << v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2];
    } else {
      const double xx = scalar(e, "inertia_xx", 0), yy = scalar(e, "inertia_yy", 0),
                   zz = scalar(e, "inertia_zz", 0), xy = scalar(e, "inertia_xy", 0),
                   xz = scalar(e, "inertia_xz", 0), yz = scalar(e, "inertia_yz", 0);
      I << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    }
    return b;
  }

  void collectBodies(const XMLElement* m) {
    if (const XMLElement* g = child(m, "Ground")) {  // 4.x
      ground_name_ = nameOf(g).empty() ? kGround : nameOf(g);
      wrap_sets_.push_back({child(g, "WrapObjectSet"), Place{kGround, Pose::Identity()}});
    }
    for (const XMLElement* e : objectsOf(child(m, "BodySet"))) {
      if (!is(e, "Body")) {
        error(e, e, "unsupported body class <" + std::string(e->Name()) + ">");
        continue;
      }
      const std::string name = nameOf(e);
      if (name.empty()) {
        error(e, e, "a body has no name");
        continue;
      }
      if (version_ < 40000 && name == ground_name_) {  // 3.x: ground is a body named "ground"
        wrap_sets_.push_back({child(e, "WrapObjectSet"), Place{kGround, Pose::Identity()}});
        continue;
      }
      if (body_index_.count(name)) {
        error(e, e, "duplicate body name '" + name + "'");
        continue;
      }
      body_index_[name] = raw_bodies_.size();
      raw_bodies_.push_back({e, readBody(e)});
      wrap_sets_.push_back({child(e, "WrapObjectSet"), Place{name, Pose::Identity()}});
    }
  }

  std::vector<std::string> bodyCandidates() const {
    std::vector<std::string> c;
    for (const RawBody& b : raw_bodies_) c.push_back(b.body.name);
    c.push_back(ground_name_);
    return c;
  }

  // A body named in a 3.x file (<parent_body>, <body>).
  std::optional<Place> bodyPlace(const std::string& name, const XMLElement* at,
                                 const XMLElement* owner) {
    if (name == ground_name_ || name == kGround) return Place{kGround, Pose::Identity()};
    if (body_index_.count(name)) return Place{name, Pose::Identity()};
    error(at, owner,
          (name.empty() ? std::string("no body given") : "unknown body '" + name + "'") +
              didYouMean(name, bodyCandidates()));
    return std::nullopt;
  }

  void addFrame(const XMLElement* f, const std::string& path) {
    if (!is(f, "PhysicalOffsetFrame")) return;
    FrameDecl d;
    d.e = f;
    d.parent_ref = textOf(childOf(f, {"socket_parent", "socket_parent_frame"}));
    d.X = makePose(bodyFixedXYZ(vector3(f, "orientation")), vector3(f, "translation"));
    frames_[path] = d;
  }

  void collectFrames(const XMLElement* m) {
    for (const XMLElement* j : objectsOf(child(m, "JointSet"))) {
      const XMLElement* frames = child(j, "frames");
      for (const XMLElement* f = frames ? frames->FirstChildElement() : nullptr; f;
           f = f->NextSiblingElement())
        addFrame(f, "/jointset/" + nameOf(j) + "/" + nameOf(f));
    }
    for (const RawBody& b : raw_bodies_) {
      const XMLElement* comps = child(b.e, "components");
      for (const XMLElement* f = comps ? comps->FirstChildElement() : nullptr; f;
           f = f->NextSiblingElement())
        addFrame(f, "/bodyset/" + b.body.name + "/" + nameOf(f));
    }
    for (const XMLElement* f : objectsOf(child(m, "ComponentSet")))
      addFrame(f, "/componentset/" + nameOf(f));
    const XMLElement* comps = child(m, "components");
    for (const XMLElement* f = comps ? comps->FirstChildElement() : nullptr; f;
         f = f->NextSiblingElement())
      addFrame(f, "/" + nameOf(f));
  }

  // A frame referenced from component path `from` (4.x sockets).
  std::optional<Place> framePlace(const std::string& ref, const std::string& from,
                                  const XMLElement* at, const XMLElement* owner, int depth = 0) {
    if (ref.empty()) {
      error(at, owner, "no frame given");
      return std::nullopt;
    }
    const std::string path = normalizePath(ref, from);
    if (path == "/ground" || path == "/" + ground_name_) return Place{kGround, Pose::Identity()};
    const std::vector<std::string> parts = text::splitNonEmpty(path, '/');
    if (parts.size() == 2 && parts[0] == "bodyset" && body_index_.count(parts[1]))
      return Place{parts[1], Pose::Identity()};
    auto it = frames_.find(path);
    if (it == frames_.end()) {  // not by path: by name, if that names one thing
      const std::string name = lastComponent(path);
      if (body_index_.count(name)) return Place{name, Pose::Identity()};
      if (name == ground_name_) return Place{kGround, Pose::Identity()};
      int hits = 0;
      for (auto f = frames_.begin(); f != frames_.end(); ++f)
        if (lastComponent(f->first) == name) it = f, ++hits;
      if (hits != 1) {
        std::vector<std::string> candidates = bodyCandidates();
        for (const auto& f : frames_) candidates.push_back(lastComponent(f.first));
        error(at, owner,
              "unknown frame '" + ref + "'" +
                  (hits > 1 ? " (several frames have that name)" : didYouMean(name, candidates)));
        return std::nullopt;
      }
    }
    if (depth > 32) {
      error(at, owner, "the frames referring to '" + ref + "' form a cycle");
      return std::nullopt;
    }
    const FrameDecl& d = it->second;
    std::optional<Place> parent = framePlace(d.parent_ref, it->first, d.e, d.e, depth + 1);
    if (!parent) return std::nullopt;
    return Place{parent->body, parent->X * d.X};
  }

  // The frame a point, marker or wrap set is attached to: <body> (3.x) or socket_parent_frame.
  std::optional<Place> attachment(const XMLElement* e, const XMLElement* owner) {
    if (const XMLElement* s = childOf(e, {"socket_parent_frame", "socket_frame"}))
      return framePlace(textOf(s), "/", s, owner);
    const XMLElement* b = childOf(e, {"body", "parent_frame"});
    if (!b) {
      error(e, owner, "no <body> or <socket_parent_frame>");
      return std::nullopt;
    }
    return version_ >= 40000 ? framePlace(textOf(b), "/", b, owner)
                             : bodyPlace(textOf(b), b, owner);
  }

  std::vector<const XMLElement*> coordinateElements(const XMLElement* j) {
    std::vector<const XMLElement*> out;
    const XMLElement* set = childOf(j, {"coordinates", "CoordinateSet"});
    if (!set) return out;
    const XMLElement* list = child(set, "objects") ? child(set, "objects") : set;
    for (const XMLElement* c = list->FirstChildElement("Coordinate"); c;
         c = c->NextSiblingElement("Coordinate"))
      out.push_back(c);
    return out;
  }

  void collectJoints3(const XMLElement* m) {
    for (const XMLElement* e : objectsOf(child(m, "BodySet"))) {
      const XMLElement* holder = child(e, "Joint");
      const XMLElement* j = holder ? holder->FirstChildElement() : nullptr;
      if (!j) continue;
      if (nameOf(e) == ground_name_) {
        error(j, j, "ground cannot have a joint");
        continue;
      }
      if (!body_index_.count(nameOf(e))) continue;  // reported
      if (flag(j, "reverse", false)) {
        error(child(j, "reverse"), j, "reversed joints are not imported");
        continue;
      }
      const XMLElement* pb = child(j, "parent_body");
      std::optional<Place> parent = bodyPlace(textOf(pb), pb ? pb : j, j);
      if (!parent) continue;
      RawJoint r;
      r.e = j;
      r.parent = *parent;
      r.parent.X = makePose(bodyFixedXYZ(vector3(j, "orientation_in_parent")),
                            vector3(j, "location_in_parent"));
      r.child = Place{nameOf(e),
                      makePose(bodyFixedXYZ(vector3(j, "orientation")), vector3(j, "location"))};
      r.coordinates = coordinateElements(j);
      raw_joints_.push_back(r);
    }
  }

  void collectJoints4(const XMLElement* m) {
    for (const XMLElement* j : objectsOf(child(m, "JointSet"))) {
      const std::string path = "/jointset/" + nameOf(j);
      const XMLElement* ps = child(j, "socket_parent_frame");
      const XMLElement* cs = child(j, "socket_child_frame");
      if (!ps || !cs) {
        error(j, j, "needs <socket_parent_frame> and <socket_child_frame>");
        continue;
      }
      std::optional<Place> parent = framePlace(textOf(ps), path, ps, j);
      std::optional<Place> kid = framePlace(textOf(cs), path, cs, j);
      if (!parent || !kid) continue;
      raw_joints_.push_back({j, *parent, *kid, coordinateElements(j)});
    }
  }

  // ---- pass 2: massless bodies welded to ground

  void findMerges() {
    bool progress = true;
    while (progress) {
      progress = false;
      for (const RawJoint& r : raw_joints_) {
        if (!is(r.e, "WeldJoint") || merged_.count(r.child.body)) continue;
        if (r.parent.body != kGround && !merged_.count(r.parent.body)) continue;
        const auto b = body_index_.find(r.child.body);
        if (b == body_index_.end() || raw_bodies_[b->second].body.mass_kg > 0) continue;
        const Pose X_GP = r.parent.body == kGround ? Pose::Identity() : merged_[r.parent.body];
        merged_[r.child.body] = X_GP * r.parent.X * r.child.X.inverse();
        merge_joints_.insert(r.e);
        warn(raw_bodies_[b->second].e,
             "massless body welded to ground (joint '" + nameOf(r.e) +
                 "'): merged into ground; what is attached to it is attached to ground");
        progress = true;
      }
    }
  }

  // A place of the file mapped through the merges.
  Place mapped(const Place& p) const {
    const auto it = merged_.find(p.body);
    return it == merged_.end() ? p : Place{kGround, it->second * p.X};
  }

  // ---- pass 3: build

  void buildBodies() {
    for (RawBody& b : raw_bodies_)
      if (!merged_.count(b.body.name)) model_.bodies.push_back(b.body);
  }

  CoordSpec readCoordinate(const XMLElement* e, const XMLElement* joint) {
    CoordSpec s;
    s.e = e;
    s.c.name = nameOf(e);
    s.c.where = where(e);
    if (s.c.name.empty()) error(e, joint, "a coordinate has no name");
    s.c.default_value = scalar(e, "default_value", 0);
    if (const XMLElement* r = child(e, "range")) {
      std::vector<double> v;
      if (numbers(r, e, 2, &v)) {
        if (v[0] > v[1])
          error(
              r, e,
              "range: min " + text::shortestNumber(v[0]) + " > max " + text::shortestNumber(v[1]));
        s.c.min = v[0];
        s.c.max = v[1];
      }
    }
    s.c.clamped = flag(e, "clamped", false);
    s.locked = flag(e, "locked", false);
    s.motion_type = text::lower(textOf(child(e, "motion_type")));
    if (flag(e, "prescribed", false))
      warn(e, "prescribed motion is not imported: the coordinate is free");
    return s;
  }

  // The transform axes of a joint type other than CustomJoint: for each of the six axes its
  // direction and the index of its coordinate (-1: none).
  bool standardAxes(const std::string& type, std::array<Vec3, 6>* axes, std::array<int, 6>* coord,
                    int* count) {
    const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
    *axes = {X, Y, Z, X, Y, Z};
    *coord = {-1, -1, -1, -1, -1, -1};
    if (type == "PinJoint") {
      *axes = {Z, X, Y, X, Y, Z};
      *coord = {0, -1, -1, -1, -1, -1};
      *count = 1;
    } else if (type == "SliderJoint") {
      *coord = {-1, -1, -1, 0, -1, -1};
      *count = 1;
    } else if (type == "UniversalJoint") {
      *coord = {0, 1, -1, -1, -1, -1};
      *count = 2;
    } else if (type == "BallJoint" || type == "GimbalJoint") {
      *coord = {0, 1, 2, -1, -1, -1};
      *count = 3;
    } else if (type == "FreeJoint") {
      *coord = {0, 1, 2, 3, 4, 5};
      *count = 6;
    } else if (type == "PlanarJoint") {
      *axes = {Z, X, Y, X, Y, Z};
      *coord = {0, -1, -1, 1, 2, -1};
      *count = 3;
    } else {
      return false;
    }
    return true;
  }

  // The six axes of a CustomJoint's SpatialTransform into `j`, coordinates in order of first
  // use (OpenSim's order). Returns false on an error (reported).
  bool customAxes(const XMLElement* je, std::vector<CoordSpec>* specs, Joint* j) {
    const XMLElement* st = child(je, "SpatialTransform");
    if (!st) {
      error(je, je, "a CustomJoint needs a <SpatialTransform>");
      return false;
    }
    std::array<const XMLElement*, 6> found{};
    for (const XMLElement* t = st->FirstChildElement("TransformAxis"); t;
         t = t->NextSiblingElement("TransformAxis")) {
      const std::string n = nameOf(t);
      int k = 0;
      while (k < 6 && n != kAxisNames[k]) ++k;
      if (k == 6) {
        error(t, je, "TransformAxis '" + n + "': not one of rotation1..3, translation1..3");
        return false;
      }
      if (found[k]) {
        error(t, je, "TransformAxis '" + n + "' given twice");
        return false;
      }
      found[k] = t;
    }
    std::vector<CoordSpec> ordered;
    bool ok = true;
    for (int k = 0; k < 6; ++k) {
      TransformAxis& a = k < 3 ? j->rotations[k] : j->translations[k - 3];
      a.axis = k % 3 == 0 ? Vec3::UnitX() : k % 3 == 1 ? Vec3::UnitY() : Vec3::UnitZ();
      a.function = ScalarFunction::constant(0);
      const XMLElement* t = found[k];
      if (!t) continue;
      const Vec3 axis = vector3(t, "axis", a.axis);
      if (!(axis.norm() > 0)) {
        error(child(t, "axis"), je, std::string(kAxisNames[k]) + ": the axis is zero");
        ok = false;
      } else {
        a.axis = axis.normalized();
      }
      const std::string coords = textOf(child(t, "coordinates"));
      const std::vector<std::string_view> names = text::splitWhitespace(coords);
      if (names.size() > 1) {
        error(child(t, "coordinates"), je,
              std::string(kAxisNames[k]) + " depends on " + std::to_string(names.size()) +
                  " coordinates (" + coords + "); somato's transform axes take 0 or 1 coordinate");
        ok = false;
        continue;
      }
      if (const XMLElement* f = functionElement(t, "function")) {
        std::optional<ScalarFunction> fn = function(f, je);
        if (!fn)
          ok = false;
        else
          a.function = *fn;
      }
      if (names.empty()) continue;
      a.coordinate = std::string(names[0]);
      bool listed = false;
      for (const CoordSpec& s : ordered) listed |= s.c.name == a.coordinate;
      if (listed) continue;
      auto s = std::find_if(specs->begin(), specs->end(),
                            [&](const CoordSpec& c) { return c.c.name == a.coordinate; });
      if (s == specs->end()) {
        std::vector<std::string> known;
        for (const CoordSpec& c : *specs) known.push_back(c.c.name);
        error(child(t, "coordinates"), je,
              std::string(kAxisNames[k]) + ": unknown coordinate '" + a.coordinate +
                  "' (not a coordinate of this joint)" + didYouMean(a.coordinate, known));
        ok = false;
        continue;
      }
      ordered.push_back(*s);
    }
    for (const CoordSpec& s : *specs) {
      bool used = false;
      for (const CoordSpec& o : ordered) used |= o.c.name == s.c.name;
      if (!used) {
        error(s.e, je, "coordinate '" + s.c.name + "' is used by no transform axis");
        ok = false;
      }
    }
    for (int start = 0; start <= 3 && ok; start += 3) {
      const auto& g = start == 0 ? j->rotations : j->translations;
      for (int p = 0; p < 3; ++p)
        for (int q = p + 1; q < 3; ++q)
          if (g[p].axis.cross(g[q].axis).norm() < 1e-5) {
            error(st, je,
                  std::string(kAxisNames[start + p]) + " and " + kAxisNames[start + q] +
                      " are collinear");
            ok = false;
          }
    }
    // OpenSim's motion type: rotational / translational where an axis moves by +-1 times
    // the coordinate, else coupled.
    for (CoordSpec& s : ordered) {
      int mt = 0;  // 0 undefined, 1 rotational, 2 translational, 3 coupled
      for (int k = 0; k < 6; ++k) {
        const TransformAxis& a = k < 3 ? j->rotations[k] : j->translations[k - 3];
        if (a.coordinate != s.c.name) continue;
        if (isLinearUnitSlope(a.function))
          mt = k < 3 ? 1 : 2;
        else if (mt == 0)
          mt = 3;
      }
      if (version_ < 40000 && !s.motion_type.empty())  // 3.x files state it
        mt = s.motion_type == "rotational" ? 1 : s.motion_type == "translational" ? 2 : 3;
      s.c.rotational = mt == 1;
      bool turns = false;  // drives a rotation (a coupled translation is harmless)
      for (const TransformAxis& a : j->rotations) turns |= a.coordinate == s.c.name;
      if (mt == 3 && turns)
        warn(s.e,
             "coupled motion type: the values are taken as they are (pose files in degrees "
             "do not convert this coordinate, as in OpenSim)");
    }
    *specs = std::move(ordered);
    return ok;
  }

  void buildJoints() {
    std::set<std::string> names;
    for (const RawJoint& r : raw_joints_) {
      if (merge_joints_.count(r.e)) continue;
      const std::string type = r.e->Name();
      Joint j;
      j.name = nameOf(r.e);
      j.where = where(r.e);
      if (j.name.empty()) error(r.e, r.e, "a joint has no name");
      if (!names.insert(j.name).second) error(r.e, r.e, "duplicate joint name '" + j.name + "'");
      const Place parent = mapped(r.parent), kid = mapped(r.child);
      if (r.child.body == kGround || kid.body == kGround) {
        error(r.e, r.e, "the child frame is on ground");
        continue;
      }
      j.parent = parent.body;
      j.child = kid.body;
      j.parent_frame = framePoseOf(parent.X);
      j.child_frame = framePoseOf(kid.X);
      std::vector<CoordSpec> specs;
      for (const XMLElement* c : r.coordinates) specs.push_back(readCoordinate(c, r.e));
      if (type == "WeldJoint") {
        j.type = JointType::Weld;
        if (!specs.empty()) error(r.e, r.e, "a WeldJoint has no coordinates");
      } else {
        j.type = JointType::Custom;
        bool ok = true;
        if (type == "CustomJoint") {
          ok = customAxes(r.e, &specs, &j);
        } else {
          std::array<Vec3, 6> axes;
          std::array<int, 6> coord;
          int count = 0;
          if (!standardAxes(type, &axes, &coord, &count)) {
            error(r.e, r.e,
                  "unsupported joint type '" + type +
                      "' (imported: CustomJoint, PinJoint, SliderJoint, UniversalJoint, "
                      "BallJoint, GimbalJoint, FreeJoint, PlanarJoint, WeldJoint)");
            continue;
          }
          if (static_cast<int>(specs.size()) != count) {
            error(r.e, r.e,
                  "a " + type + " has " + std::to_string(count) + " coordinate(s), this one " +
                      std::to_string(specs.size()));
            continue;
          }
          for (int k = 0; k < 6; ++k) {
            TransformAxis& a = k < 3 ? j.rotations[k] : j.translations[k - 3];
            a.axis = axes[k];
            a.function = ScalarFunction::constant(0);
            if (coord[k] < 0) continue;
            a.coordinate = specs[coord[k]].c.name;
            a.function = ScalarFunction::linear(1, 0);
            specs[coord[k]].c.rotational = k < 3;
          }
        }
        if (!ok) continue;
      }
      const int index = static_cast<int>(model_.joints.size());
      for (CoordSpec& s : specs) {
        if (coords_.count(s.c.name)) {
          error(s.e, r.e, "duplicate coordinate name '" + s.c.name + "'");
          continue;
        }
        coords_[s.c.name] = CoordRef{index, s.e, s.locked};
        coord_paths_["/jointset/" + j.name + "/" + s.c.name] = s.c.name;
        j.coordinates.push_back(s.c);
      }
      model_.joints.push_back(std::move(j));
      joint_elements_.push_back(r.e);
    }
  }

  // A coordinate named by a 3.x element's text or a 4.x socket path; "" if absent or unknown
  // (unknown ones are reported).
  std::string coordinateName(const XMLElement* e, const XMLElement* owner) {
    const std::string ref = textOf(e);
    if (ref.empty()) return "";
    const auto p = coord_paths_.find(normalizePath(ref, "/"));
    if (p != coord_paths_.end() && coords_.count(p->second)) return p->second;
    const std::string name = lastComponent(ref);
    if (coords_.count(name)) return name;
    std::vector<std::string> known;
    for (const auto& c : coords_) known.push_back(c.first);
    error(e, owner,
          (p != coord_paths_.end() ? "coordinate '" + ref + "' was already baked by a coupler"
                                   : "unknown coordinate '" + ref + "'" + didYouMean(name, known)));
    return "";
  }

  JointCoordinate* findCoordinate(const std::string& name) {
    const auto it = coords_.find(name);
    if (it == coords_.end()) return nullptr;
    for (JointCoordinate& c : model_.joints[it->second.joint].coordinates)
      if (c.name == name) return &c;
    return nullptr;
  }

  void buildWrapSurfaces() {
    for (const auto& [set, place] : wrap_sets_) {
      for (const XMLElement* w : objectsOf(set)) {
        const std::string name = nameOf(w);
        const std::string type = w->Name();
        if (wraps_.count(name)) {
          error(w, w, "duplicate wrap object name '" + name + "'");
          continue;
        }
        wraps_[name] = false;
        WrapSurface s;
        s.name = name;
        s.where = where(w);
        if (type == "WrapCylinder") {
          s.shape = WrapSurface::Shape::Cylinder;
          s.dimensions_m = Vec3(scalar(w, "radius", 0), scalar(w, "length", 0), 0);
        } else if (type == "WrapSphere") {
          s.shape = WrapSurface::Shape::Sphere;
          s.dimensions_m = Vec3(scalar(w, "radius", 0), 0, 0);
        } else if (type == "WrapEllipsoid") {
          s.shape = WrapSurface::Shape::Ellipsoid;
          s.dimensions_m = vector3(w, "dimensions");
        } else if (type == "WrapTorus") {
          s.shape = WrapSurface::Shape::Torus;
          s.dimensions_m = Vec3(scalar(w, "inner_radius", 0), scalar(w, "outer_radius", 0), 0);
        } else {
          warn(w, "wrap object class " + type +
                      " not imported (imported: WrapCylinder, "
                      "WrapSphere, WrapEllipsoid, WrapTorus); paths lose their wrap over it");
          continue;
        }
        const int used = s.shape == WrapSurface::Shape::Sphere      ? 1
                         : s.shape == WrapSurface::Shape::Ellipsoid ? 3
                                                                    : 2;
        for (int k = 0; k < used; ++k)
          if (!(s.dimensions_m[k] > 0)) {
            error(w, w, "wrap object dimensions must be > 0");
            break;
          }
        if (!flag(w, "active", true)) {
          warn(w, "inactive wrap object: not imported; paths lose their wrap over it",
               child(w, "active"));
          continue;
        }
        const std::string q = text::lower(textOf(child(w, "quadrant")));
        static const std::map<std::string, std::string> quadrants = {
            {"", "all"},  {"all", "all"}, {"x", "+x"}, {"+x", "+x"}, {"-x", "-x"}, {"y", "+y"},
            {"+y", "+y"}, {"-y", "-y"},   {"z", "+z"}, {"+z", "+z"}, {"-z", "-z"}};
        const auto qi = quadrants.find(q);
        if (qi == quadrants.end())
          error(child(w, "quadrant"), w, "quadrant '" + q + "': expected all, x, -x, y, -y, z, -z");
        else
          s.quadrant = qi->second;
        const Place p = mapped(place);
        s.body = p.body;
        s.pose = framePoseOf(p.X * makePose(bodyFixedXYZ(vector3(w, "xyz_body_rotation")),
                                            vector3(w, "translation")));
        wraps_[name] = true;
        model_.wrap_surfaces.push_back(s);
      }
    }
  }

  void buildMarkers(const XMLElement* set) {
    for (const XMLElement* e : objectsOf(set)) {
      std::optional<Place> at = attachment(e, e);
      if (!at) continue;
      const Place p = mapped(*at);
      if (p.body == kGround) {
        warn(e, "marker on ground: not imported (somato's markers are on moving bodies)");
        continue;
      }
      Marker mk;
      mk.name = nameOf(e);
      mk.body = p.body;
      mk.position_m = p.X * (vector3(e, "location"));
      mk.where = where(e);
      model_.markers.push_back(mk);
    }
  }

  // One path point into `wire`; false if it could not be read (reported).
  bool pathPoint(const XMLElement* e, const XMLElement* force, Wire* wire) {
    const std::string type = e->Name();
    const bool conditional = type == "ConditionalPathPoint" || type == "MuscleViaPoint";
    const bool moving = type == "MovingPathPoint" || type == "MovingMusclePoint";
    if (!conditional && !moving && type != "PathPoint" && type != "MusclePoint") {
      error(e, force,
            "unsupported path point class '" + type +
                "' (imported: PathPoint, ConditionalPathPoint, MovingPathPoint)");
      return false;
    }
    std::optional<Place> at = attachment(e, force);
    if (!at) return false;
    const Place p = mapped(*at);
    AttachmentPoint q;
    q.body = p.body;
    const Vec3 location = vector3(e, "location");
    q.position_m = p.X * (location);
    if (conditional) {
      q.condition_coordinate =
          coordinateName(childOf(e, {"coordinate", "socket_coordinate"}), force);
      if (q.condition_coordinate.empty()) {
        if (!childOf(e, {"coordinate", "socket_coordinate"}))
          error(e, force, type + " '" + nameOf(e) + "' names no coordinate");
        return false;
      }
      std::vector<double> r;
      const XMLElement* re = child(e, "range");
      if (!re) {
        error(e, force, type + " '" + nameOf(e) + "' has no <range>");
        return false;
      }
      if (!numbers(re, force, 2, &r)) return false;
      q.condition_min = r[0];
      q.condition_max = r[1];
    }
    if (moving) {
      MovingPoint mp;
      const bool rotated = !p.X.linear().isApprox(Mat3::Identity(), 1e-12);
      bool any = false;
      for (int k = 0; k < 3; ++k) {
        const std::string axis(1, "xyz"[k]);
        const XMLElement* f = functionElement(e, (axis + "_location").c_str());
        const XMLElement* ce = childOf(
            e, {(axis + "_coordinate").c_str(), ("socket_" + axis + "_coordinate").c_str()});
        const std::string coord = coordinateName(ce, force);
        if (ce && !textOf(ce).empty() && coord.empty()) return false;
        std::optional<ScalarFunction> fn =
            f ? function(f, force)
              : std::optional<ScalarFunction>(ScalarFunction::constant(location[k]));
        if (!fn) return false;
        if (coord.empty()) {  // OpenSim evaluates it at 0
          q.position_m[k] = fn->value(0);
          continue;
        }
        mp.coordinate[k] = coord;
        mp.function[k] = *fn;
        any = true;
      }
      if (any && rotated) {
        error(e, force, "a MovingPathPoint on a rotated frame is not imported");
        return false;
      }
      if (any) {
        Vec3 fixed = q.position_m;  // components without a coordinate, in the frame
        for (int k = 0; k < 3; ++k) {
          if (mp.coordinate[k].empty()) {
            q.position_m[k] = fixed[k] + p.X.translation()[k];
            continue;
          }
          mp.function[k] = shifted(mp.function[k], p.X.translation()[k]);
          const JointCoordinate* c = findCoordinate(mp.coordinate[k]);
          q.position_m[k] = mp.function[k].value(c ? c->default_value : 0);
        }
        q.moving = mp;
      } else {
        q.position_m = p.X * (q.position_m);
      }
    }
    points_.push_back(PointRef{static_cast<int>(model_.wires.size()), wire->points.size(), e});
    wire->points.push_back(q);
    return true;
  }

  bool geometryPath(const XMLElement* force, Wire* w) {
    const XMLElement* path = child(force, "GeometryPath");
    if (!path) {
      error(force, force, "no <GeometryPath>");
      return false;
    }
    const XMLElement* set = childOf(path, {"PathPointSet", "MusclePointSet"});
    bool ok = true;
    for (const XMLElement* e : objectsOf(set)) ok = pathPoint(e, force, w) && ok;
    const int n = static_cast<int>(w->points.size());
    for (const XMLElement* pw : objectsOf(childOf(path, {"PathWrapSet", "MuscleWrapSet"}))) {
      const XMLElement* obj = child(pw, "wrap_object");
      const std::string name = textOf(obj);
      const auto it = wraps_.find(name);
      if (it == wraps_.end()) {
        std::vector<std::string> known;
        for (const auto& k : wraps_) known.push_back(k.first);
        error(obj ? obj : pw, force,
              "unknown wrap object '" + name + "'" + didYouMean(name, known));
        ok = false;
        continue;
      }
      if (!it->second) {
        warn(force, "wrap over '" + name + "' dropped (the wrap object is not imported)", pw);
        continue;
      }
      WireWrap ww;
      ww.surface = name;
      if (const XMLElement* r = child(pw, "range")) {
        std::vector<double> v;
        if (!numbers(r, force, 2, &v)) {
          ok = false;
          continue;
        }
        for (int k = 0; k < 2; ++k) {
          if (v[k] != std::floor(v[k]) || v[k] > n) {
            error(r, force,
                  "wrap range " + text::shortestNumber(v[k]) + ": not a path point number (1.." +
                      std::to_string(n) + ", or -1 for the end)");
            ok = false;
          }
        }
        // OpenSim: 1-based point numbers, < 1 = the first / last point.
        ww.range_begin = v[0] < 1 ? -1 : static_cast<int>(v[0]) - 1;
        ww.range_end = v[1] < 1 ? -1 : static_cast<int>(v[1]) - 1;
      }
      w->wraps.push_back(ww);
    }
    return ok;
  }

  void buildForces(const XMLElement* set) {
    for (const XMLElement* f : objectsOf(set)) {
      const std::string type = f->Name();
      const bool muscle = muscleClasses().count(type) > 0;
      const bool ligament = type == "Ligament";
      if (!muscle && !ligament) {
        warn(f, type + " not imported (somato has no equivalent force element)");
        continue;
      }
      if (flag(f, "isDisabled", false) || !flag(f, "appliesForce", true)) {
        warn(f, "disabled " + type + ": not imported");
        continue;
      }
      Wire w;
      w.name = nameOf(f);
      w.where = where(f);
      w.kind = muscle ? WireKind::Muscle : WireKind::Ligament;
      const size_t first_point = points_.size();
      if (!geometryPath(f, &w)) {
        points_.resize(first_point);
        continue;
      }
      if (ligament) {
        bool has = false;
        const double l0 = scalar(f, "resting_length", 0, &has);
        if (has) w.slack_length_m = l0;
        warn(f,
             "Ligament: resting_length imported as slack_length; its force-length curve "
             "and pcsa_force are not imported");
      } else {
        muscleParameters(f, type, &w);
      }
      model_.wires.push_back(std::move(w));
    }
  }

  void muscleParameters(const XMLElement* f, const std::string& type, Wire* w) {
    auto param = [&](std::initializer_list<const char*> tags, double fallback, const char* what,
                     bool warn_missing) {
      for (const char* t : tags) {
        bool found = false;
        const double v = scalar(f, t, fallback, &found);
        if (found) return v;
      }
      if (warn_missing)
        warn(f, std::string(what) + " missing: OpenSim's default " +
                    text::shortestNumber(fallback) + " used");
      return fallback;
    };
    w->max_isometric_force_N = param({"max_isometric_force"}, 1000, "max_isometric_force", true);
    w->optimal_fiber_length_m = param({"optimal_fiber_length"}, 0.1, "optimal_fiber_length", true);
    w->tendon_slack_length_m = param({"tendon_slack_length"}, 0.2, "tendon_slack_length", true);
    w->pennation_angle_rad =
        param({"pennation_angle_at_optimal", "pennation_angle"}, 0, "pennation angle", false);
    if (type.rfind("Schutte1993", 0) == 0 || type.rfind("Delp1990", 0) == 0) {
      warn(f, type +
                  ": F_max, l_opt, l_ts and pennation imported; its curves and its "
                  "time-scaled contraction velocity are not (somato's defaults apply)");
      return;
    }
    // Thelen2003Muscle_Deprecated (and 2.x Thelen2003Muscle) call it Vmax.
    w->max_contraction_velocity_per_s =
        param({"max_contraction_velocity", "Vmax"}, 10, "max_contraction_velocity", false);
  }

  // ---- constraints and locked coordinates

  // Every use of coordinate `from` (transform axes of its joint, moving path points) becomes
  // function(inner(to)); `to` empty: inner is a constant. Returns the number of uses.
  int substitute(const std::string& from, const std::string& to, const ScalarFunction& inner,
                 const XMLElement* owner) {
    int uses = 0;
    const bool constant = to.empty();
    const double value = constant ? inner.value(0) : 0;
    auto replace = [&](std::string* coordinate, ScalarFunction* f) {
      if (*coordinate != from) return;
      *f = constant ? ScalarFunction::constant(f->value(value)) : f->composed(inner);
      *coordinate = to;
      ++uses;
    };
    Joint& j = model_.joints[coords_[from].joint];
    for (TransformAxis& a : j.rotations) replace(&a.coordinate, &a.function);
    for (TransformAxis& a : j.translations) replace(&a.coordinate, &a.function);
    for (size_t i = 0; i < points_.size(); ++i) {
      const PointRef& r = points_[i];
      if (r.wire < 0) continue;
      AttachmentPoint& q = model_.wires[r.wire].points[r.point];
      if (q.moving)
        for (int k = 0; k < 3; ++k) {
          std::string& c = q.moving->coordinate[k];
          if (c != from) continue;
          replace(&c, &q.moving->function[k]);
          if (constant) {
            q.position_m[k] = q.moving->function[k].value(0);
            c.clear();
          }
        }
      if (q.moving && q.moving->coordinate[0].empty() && q.moving->coordinate[1].empty() &&
          q.moving->coordinate[2].empty())
        q.moving.reset();
      if (q.condition_coordinate != from) continue;
      ++uses;
      if (constant) {
        if (value >= q.condition_min && value <= q.condition_max) {
          q.condition_coordinate.clear();
          q.condition_min = -std::numeric_limits<double>::infinity();
          q.condition_max = std::numeric_limits<double>::infinity();
        } else {
          removed_points_.insert(i);
        }
        continue;
      }
      const double s = inner.kind() == ScalarFunction::Kind::Linear && !inner.inner()
                           ? inner.coefficients()[0] * inner.scale()
                           : 0;
      if (s != 0) {  // from = s to + b: the range maps back through the inverse
        const double b = inner.coefficients()[1] * inner.scale();
        double lo = (q.condition_min - b) / s, hi = (q.condition_max - b) / s;
        if (lo > hi) std::swap(lo, hi);
        q.condition_coordinate = to;
        q.condition_min = lo;
        q.condition_max = hi;
      } else {
        warn(r.e ? r.e : owner,
             "condition on '" + from + "', which is coupled to '" + to +
                 "' by a nonlinear function: the condition is dropped (the point is always on "
                 "the path)");
        q.condition_coordinate.clear();
        q.condition_min = -std::numeric_limits<double>::infinity();
        q.condition_max = std::numeric_limits<double>::infinity();
      }
    }
    return uses;
  }

  void removeCoordinate(const std::string& name) {
    Joint& j = model_.joints[coords_[name].joint];
    j.coordinates.erase(std::remove_if(j.coordinates.begin(), j.coordinates.end(),
                                       [&](const JointCoordinate& c) { return c.name == name; }),
                        j.coordinates.end());
    coords_.erase(name);
  }

  void buildConstraints(const XMLElement* set) {
    for (const XMLElement* c : objectsOf(set)) {
      const std::string type = c->Name();
      if (type != "CoordinateCouplerConstraint") {
        warn(c, type + " not imported (somato has no equivalent constraint)");
        continue;
      }
      if (flag(c, "isDisabled", false) || !flag(c, "isEnforced", true)) {
        warn(c, "disabled constraint: not imported");
        continue;
      }
      const XMLElement* fe = functionElement(c, "coupled_coordinates_function");
      const XMLElement* ie = child(c, "independent_coordinate_names");
      const XMLElement* de = child(c, "dependent_coordinate_name");
      if (!fe || !ie || !de) {
        error(c, c,
              "needs coupled_coordinates_function, independent_coordinate_names and "
              "dependent_coordinate_name");
        continue;
      }
      const std::vector<std::string_view> ind = text::splitWhitespace(textOf(ie));
      if (ind.size() != 1) {
        warn(c,
             "coupler with " + std::to_string(ind.size()) +
                 " independent coordinates: not imported (its coordinates stay free)",
             ie);
        continue;
      }
      const std::string dependent = coordinateName(de, c);
      const std::string independent = coordinateName(ie, c);
      std::optional<ScalarFunction> f = function(fe, c);
      if (dependent.empty() || independent.empty() || !f) continue;
      if (dependent == independent) {
        error(de, c, "the dependent coordinate is also the independent one");
        continue;
      }
      const double s = scalar(c, "scale_factor", 1);
      if (coords_[dependent].joint != coords_[independent].joint) {
        warn(c, "'" + dependent + "' and '" + independent +
                    "' belong to different joints: the coupler is not imported (both stay free)");
        continue;
      }
      const ScalarFunction g = s == 1 ? *f : f->scaled(s);
      const int uses = substitute(dependent, independent, g, c);
      removeCoordinate(dependent);
      warn(c, "coupler baked: '" + dependent + "' = " + g.describe() + " of '" + independent +
                  "' in its " + std::to_string(uses) + " use(s); '" + dependent +
                  "' is no longer a coordinate");
    }
  }

  void bakeLockedCoordinates() {
    std::vector<std::string> locked;
    for (const auto& [name, ref] : coords_)
      if (ref.locked) locked.push_back(name);
    for (const std::string& name : locked) {
      const JointCoordinate* c = findCoordinate(name);
      const double v = c ? c->default_value : 0;
      const CoordRef ref = coords_[name];
      const int uses = substitute(name, "", ScalarFunction::constant(v), ref.e);
      removeCoordinate(name);
      warn(ref.e, "locked coordinate: baked as a constant at its default value " +
                      text::shortestNumber(v) + " in its " + std::to_string(uses) + " use(s)");
    }
    // Conditional points whose condition can never hold any more.
    if (removed_points_.empty()) return;
    for (auto it = removed_points_.rbegin(); it != removed_points_.rend(); ++it) {
      const PointRef& r = points_[*it];
      warn(r.e, "conditional path point of '" + model_.wires[r.wire].name +
                    "' is off the path at the locked value: removed");
      std::vector<AttachmentPoint>& pts = model_.wires[r.wire].points;
      pts.erase(pts.begin() + static_cast<long>(r.point));
      for (WireWrap& w : model_.wires[r.wire].wraps) {
        if (w.range_begin > static_cast<int>(r.point)) --w.range_begin;
        if (w.range_end >= static_cast<int>(r.point)) --w.range_end;
      }
    }
  }

  // Custom joints without coordinates (all fixed, or all baked) become welds with the fixed
  // transform folded into the child frame: X_CM' = X_CM inverse(X_FM).
  void foldFixedJoints() {
    for (size_t i = 0; i < model_.joints.size(); ++i) {
      Joint& j = model_.joints[i];
      if (j.type != JointType::Custom || !j.coordinates.empty()) continue;
      Pose X_FM = Pose::Identity();
      for (const TransformAxis& a : j.rotations)
        X_FM.rotate(Eigen::AngleAxisd(a.function.value(0), a.axis));
      for (const TransformAxis& a : j.translations)
        X_FM.translation() += a.function.value(0) * a.axis;
      const Pose X_CM =
          makePose(rotationFromVector(j.child_frame.rotation_rad), j.child_frame.position_m);
      j.child_frame = framePoseOf(X_CM * X_FM.inverse());
      j.type = JointType::Weld;
      j.rotations = {};
      j.translations = {};
      warn(joint_elements_[i], "no coordinates left: imported as a weld");
    }
  }

  void reportOtherSets(const XMLElement* m) {
    for (const char* set : {"ControllerSet", "ProbeSet", "ContactGeometrySet", "ComponentSet"})
      for (const XMLElement* e : objectsOf(child(m, set)))
        if (!is(e, "PhysicalOffsetFrame"))
          warn(e, std::string(e->Name()) + " (in " + set + ") not imported");
    static const std::set<std::string> known = {
        "credits",       "publications",  "length_units",
        "force_units",   "gravity",       "Ground",
        "BodySet",       "JointSet",      "ConstraintSet",
        "ForceSet",      "MarkerSet",     "ContactGeometrySet",
        "ControllerSet", "ProbeSet",      "ComponentSet",
        "defaults",      "FrameGeometry", "attached_geometry",
        "components",    "WrapObjectSet", "assembly_accuracy",
        "validate_mesh", "Appearance"};
    for (const XMLElement* e = m->FirstChildElement(); e; e = e->NextSiblingElement())
      if (!known.count(e->Name())) warn(e, "<" + std::string(e->Name()) + "> not imported");
  }

  void fixMassProperties() {
    for (Body& b : model_.bodies) {
      const RawBody& raw = raw_bodies_[body_index_[b.name]];
      if (!(b.mass_kg > 0)) {
        warn(raw.e, "mass " + text::shortestNumber(b.mass_kg) + " kg: set to " +
                        text::shortestNumber(options_.min_mass_kg) +
                        " kg (somato's bodies need mass > 0)");
        b.mass_kg = options_.min_mass_kg;
      }
      Mat3& I = b.inertia_com_B_kgm2;
      if (!I.allFinite()) continue;  // reported by validate
      const Vec3 m = Eigen::SelfAdjointEigenSolver<Mat3>(I, Eigen::EigenvaluesOnly).eigenvalues();
      if (m(0) > 0 && m(0) + m(1) >= m(2) * (1 - 1e-9)) continue;
      const double add = std::max({0.0, m(2) - m(0) - m(1), -m(0)}) + options_.min_inertia_kgm2;
      I += add * Mat3::Identity();
      warn(raw.e, "inertia (principal moments " + text::shortestNumber(m(0)) + ", " +
                      text::shortestNumber(m(1)) + ", " + text::shortestNumber(m(2)) +
                      " kg m^2) is not a valid rigid-body inertia: " + text::shortestNumber(add) +
                      " kg m^2 added to each principal moment");
    }
  }

  std::string label_;
  OsimImportOptions options_;
  int version_ = 0;
  std::string ground_name_ = kGround;
  Model model_;
  std::vector<Diagnostic> warnings_;
  std::vector<RawBody> raw_bodies_;
  std::map<std::string, size_t> body_index_;
  std::map<std::string, FrameDecl> frames_;
  std::vector<RawJoint> raw_joints_;
  std::vector<const XMLElement*> joint_elements_;  // per model_.joints
  std::vector<std::pair<const XMLElement*, Place>> wrap_sets_;
  std::map<std::string, Pose> merged_;  // body -> X_GB
  std::set<const XMLElement*> merge_joints_;
  std::map<std::string, CoordRef> coords_;
  std::map<std::string, std::string> coord_paths_;
  std::map<std::string, bool> wraps_;  // name -> imported
  std::vector<PointRef> points_;
  std::set<size_t> removed_points_;
};

OsimImport parseDocument(tinyxml2::XMLDocument& doc, const std::string& label,
                         const OsimImportOptions& options) {
  if (doc.Error())
    throw InputError({Diagnostic{label, doc.ErrorLineNum(), "", "", describeXmlError(doc)}});
  const XMLElement* root = doc.RootElement();
  if (!root) throw InputError({Diagnostic{label, 0, "", "", "no XML root element"}});
  Importer importer(label, options);
  OsimImport out = importer.run(root);
  if (!importer.errors_.empty()) throw InputError(std::move(importer.errors_));
  return out;
}

}  // namespace osim_import_detail

using osim_import_detail::parseDocument;

OsimImport parseOsim(const std::string& xml, const std::string& file_label,
                     const OsimImportOptions& options) {
  tinyxml2::XMLDocument doc;
  doc.Parse(xml.c_str(), xml.size());
  return parseDocument(doc, file_label, options);
}

OsimImport importOsim(const std::string& path, const OsimImportOptions& options) {
  OsimImport out = parseOsim(readInputFile(path, "OpenSim model file"), path, options);
  out.model.source_file = path;
  return out;
}

bool isOsimPath(const std::string& path) {
  return path.size() >= 5 && text::lower(path.substr(path.size() - 5)) == ".osim";
}

std::string formatOsimReport(const OsimImport& in) {
  const Model& m = in.model;
  size_t coordinates = 0, muscles = 0, fixed = 0, conditional = 0, moving = 0, wraps = 0;
  for (const Joint& j : m.joints) coordinates += j.coordinates.size();
  for (const Wire& w : m.wires) {
    muscles += w.kind == WireKind::Muscle;
    wraps += w.wraps.size();
    for (const AttachmentPoint& p : w.points) {
      if (p.moving)
        ++moving;
      else if (!p.condition_coordinate.empty())
        ++conditional;
      else
        ++fixed;
    }
  }
  std::string out =
      "OpenSim Version " + std::to_string(in.version) + ": " + std::to_string(m.bodies.size()) +
      " bodies, " + std::to_string(m.joints.size()) + " joints, " + std::to_string(coordinates) +
      " coordinates, " + std::to_string(muscles) + " muscles, " +
      std::to_string(m.wires.size() - muscles) + " other wires, path points " +
      std::to_string(fixed) + " fixed + " + std::to_string(conditional) + " conditional + " +
      std::to_string(moving) + " moving, " + std::to_string(m.wrap_surfaces.size()) +
      " wrap surfaces (" + std::to_string(wraps) + " wraps), " + std::to_string(m.markers.size()) +
      " markers; " + std::to_string(in.warnings.size()) + " warning(s)\n";
  for (const Diagnostic& d : in.warnings) out += "warning: " + d.str() + "\n";
  return out;
}

}  // namespace somato
