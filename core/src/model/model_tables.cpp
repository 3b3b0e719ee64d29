// The table reader and generator (see model_tables.h and docs/human53.md).
#include <somato/core/model/model_tables.h>

#include <somato/core/model/joint_limit.h>
#include <somato/core/model/mirror.h>
#include <somato/core/model/model_xml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace somato {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// One table row: its tokens (comment removed) and where it is.
struct Row {
  std::vector<std::string> tokens;
  std::string file;
  int line = 0;
};

class Reader {
 public:
  explicit Reader(std::string dir) : dir_(std::move(dir)) {}

  std::vector<Row> table(const std::string& name, bool required = true) {
    const std::string path = (std::filesystem::path(dir_) / name).string();
    std::ifstream in(path);
    std::vector<Row> rows;
    if (!in) {
      if (required) problem(path, 0, name, "", "cannot read the table");
      return rows;
    }
    std::string text;
    int line = 0;
    while (std::getline(in, text)) {
      ++line;
      const size_t hash = text.find('#');
      if (hash != std::string::npos) text.resize(hash);
      std::istringstream ss(text);
      Row r;
      r.file = path;
      r.line = line;
      for (std::string t; ss >> t;) r.tokens.push_back(t);
      if (!r.tokens.empty()) rows.push_back(std::move(r));
    }
    return rows;
  }

  void problem(const std::string& file, int line, const std::string& element,
               const std::string& name, const std::string& message) {
    problems_.push_back(Diagnostic{file, line, element, name, message});
  }
  void problem(const Row& r, const std::string& message) {
    problem(r.file, r.line, r.tokens.empty() ? "" : r.tokens[0],
            r.tokens.size() > 1 ? r.tokens[1] : "", message);
  }

  /// A number, locale independent; reports and returns 0 on failure.
  double number(const Row& r, const std::string& s, const std::string& what) {
    const char* b = s.c_str();
    const char* end = b + s.size();
    if (b != end && *b == '+') ++b;
    double v = 0;
    const auto [ptr, ec] = std::from_chars(b, end, v);
    if (s.empty() || ec != std::errc() || ptr != end || !std::isfinite(v)) {
      problem(r, what + ": '" + s + "' is not a number");
      return 0;
    }
    return v;
  }
  /// "x,y,z" (exactly `n` numbers).
  std::vector<double> numbers(const Row& r, const std::string& s, size_t n,
                              const std::string& what) {
    std::vector<double> v;
    std::string item;
    std::istringstream ss(s);
    while (std::getline(ss, item, ',')) v.push_back(number(r, item, what));
    if (n != 0 && v.size() != n) {
      problem(r, what + ": expected " + std::to_string(n) + " comma-separated numbers, got '" + s +
                     "'");
      v.resize(n, 0.0);
    }
    return v;
  }
  Vec3 vec3(const Row& r, const std::string& s, const std::string& what) {
    const std::vector<double> v = numbers(r, s, 3, what);
    return Vec3(v[0], v[1], v[2]);
  }
  bool enough(const Row& r, size_t n, const std::string& columns) {
    if (r.tokens.size() >= n) return true;
    problem(r, "expected " + std::to_string(n) + " columns (" + columns + "), got " +
                   std::to_string(r.tokens.size()));
    return false;
  }

  const std::string& dir() const { return dir_; }
  std::vector<Diagnostic>& problems() { return problems_; }

 private:
  std::string dir_;
  std::vector<Diagnostic> problems_;
};

/// key=value tokens of a row from column `first`; the rest (positional) returned in order.
std::vector<std::string> splitKeys(const Row& r, size_t first,
                                   std::map<std::string, std::string>& keys) {
  std::vector<std::string> rest;
  for (size_t i = first; i < r.tokens.size(); ++i) {
    const std::string& t = r.tokens[i];
    const size_t eq = t.find('=');
    if (eq != std::string::npos && t.find(':') == std::string::npos)
      keys[t.substr(0, eq)] = t.substr(eq + 1);
    else
      rest.push_back(t);
  }
  return rest;
}

/// Name of part i (1-based) of a fan: the index goes before the side suffix.
std::string partName(const std::string& name, int i) {
  for (const char* side : {"_r", "_l"})
    if (hasSuffix(name, side))
      return name.substr(0, name.size() - 2) + "_" + std::to_string(i) + side;
  return name + "_" + std::to_string(i);
}

struct BodyRow {
  Vec3 origin_world_m = Vec3::Zero();
};

}  // namespace

Model generateModelFromTables(const std::string& directory) {
  Reader rd(directory);
  Model m;
  double body_mass_kg = 0, specific_tension_Pa = 0, ligament_slack_ratio = 1;

  // model.tsv
  for (const Row& r : rd.table("model.tsv")) {
    const std::string& key = r.tokens[0];
    auto rest = [&]() {
      std::string s;
      for (size_t i = 1; i < r.tokens.size(); ++i) s += (i > 1 ? " " : "") + r.tokens[i];
      return s;
    };
    if (key == "name" && rd.enough(r, 2, "name NAME"))
      m.name = r.tokens[1];
    else if (key == "description")
      m.description += (m.description.empty() ? "" : "\n") + rest();
    else if (key == "mass_kg" && rd.enough(r, 2, "mass_kg M"))
      body_mass_kg = rd.number(r, r.tokens[1], "mass_kg");
    else if (key == "stature_m") {
    }  // documentation only (docs/human53.md)
    else if (key == "specific_tension_Pa" && rd.enough(r, 2, "specific_tension_Pa S"))
      specific_tension_Pa = rd.number(r, r.tokens[1], "specific_tension_Pa");
    else if (key == "ligament_slack_ratio" && rd.enough(r, 2, "ligament_slack_ratio R"))
      ligament_slack_ratio = rd.number(r, r.tokens[1], "ligament_slack_ratio");
    else if (key == "defaults" && rd.enough(r, 3, "defaults KIND stiffness=K damping=D")) {
      KindDefaults* d = r.tokens[1] == "muscle"      ? &m.muscle_defaults
                        : r.tokens[1] == "tendon"    ? &m.tendon_defaults
                        : r.tokens[1] == "ligament"  ? &m.ligament_defaults
                        : r.tokens[1] == "cartilage" ? &m.cartilage_defaults
                                                     : nullptr;
      if (!d) {
        rd.problem(r, "unknown kind '" + r.tokens[1] + "'");
        continue;
      }
      std::map<std::string, std::string> keys;
      splitKeys(r, 2, keys);
      for (const auto& [k, v] : keys) {
        if (k == "stiffness")
          d->stiffness_N_per_m = rd.number(r, v, k);
        else if (k == "damping")
          d->damping_Ns_per_m = rd.number(r, v, k);
        else if (k == "failure_N")
          d->failure_load_N = rd.number(r, v, k);
        else
          rd.problem(r, "unknown key '" + k + "'");
      }
    } else if (key != "name" && key != "mass_kg" && key != "specific_tension_Pa" &&
               key != "ligament_slack_ratio" && key != "defaults")
      rd.problem(r, "unknown model setting '" + key + "'");
  }
  if (body_mass_kg <= 0)
    rd.problem(rd.dir() + "/model.tsv", 0, "mass_kg", "", "missing or not > 0");

  // segments.tsv: segment mass_percent
  std::map<std::string, double> segment_percent;
  for (const Row& r : rd.table("segments.tsv"))
    if (rd.enough(r, 2, "segment mass_percent"))
      segment_percent[r.tokens[0]] = rd.number(r, r.tokens[1], "mass_percent");

  // bodies.tsv: name joint_name type parent origin_world region segment share com rg ranges_deg
  std::map<std::string, Vec3> origin;  // neutral world position of each body's origin
  origin["ground"] = Vec3::Zero();
  const char* kBodyColumns =
      "name joint type parent origin_world region segment share com rg ranges_deg";
  for (const Row& r : rd.table("bodies.tsv")) {
    if (!rd.enough(r, 11, kBodyColumns)) continue;
    const auto& t = r.tokens;
    Body b;
    b.name = t[0];
    b.region = t[5];
    b.where = {r.file, r.line};
    // segment "UPT+MPT" with shares "0.56+0.2": the body takes those fractions of each.
    {
      std::vector<std::string> segs, shares;
      std::string item;
      std::istringstream s1(t[6]), s2(t[7]);
      while (std::getline(s1, item, '+')) segs.push_back(item);
      while (std::getline(s2, item, '+')) shares.push_back(item);
      if (segs.size() != shares.size())
        rd.problem(r, "segment and share columns differ in their number of '+' terms");
      for (size_t i = 0; i < std::min(segs.size(), shares.size()); ++i) {
        const auto seg = segment_percent.find(segs[i]);
        if (seg == segment_percent.end())
          rd.problem(r, "unknown segment '" + segs[i] + "'");
        else
          b.mass_kg += body_mass_kg * seg->second / 100 * rd.number(r, shares[i], "share");
      }
    }
    b.com_B_m = rd.vec3(r, t[8], "com");
    const Vec3 rg = rd.vec3(r, t[9], "rg");
    b.inertia_com_B_kgm2 = (b.mass_kg * rg.cwiseProduct(rg)).asDiagonal();
    Joint j;
    j.name = t[1];
    j.child = b.name;
    j.parent = t[3];
    j.where = b.where;
    const std::string& type = t[2];
    if (type == "free")
      j.type = JointType::Free;
    else if (type == "ball")
      j.type = JointType::Ball;
    else if (type == "weld")
      j.type = JointType::Weld;
    else if (type.rfind("pin:", 0) == 0) {
      j.type = JointType::Pin;
      j.axis = rd.vec3(r, type.substr(4), "pin axis").normalized();
    } else
      rd.problem(r, "unknown joint type '" + type + "' (free, ball, pin:x,y,z, weld)");
    const Vec3 o = rd.vec3(r, t[4], "origin_world");
    const auto parent = origin.find(j.parent);
    if (parent == origin.end())
      rd.problem(r, "parent '" + j.parent + "' is not listed above this row");
    else
      j.parent_frame.position_m = o - parent->second;
    origin[b.name] = parent == origin.end() ? o : Vec3(parent->second + j.parent_frame.position_m);
    if (t[10] != "-") {
      std::string item;
      std::istringstream ss(t[10]);
      while (std::getline(ss, item, ',')) {
        const size_t eq = item.find('='), colon = item.find(':');
        if (eq == std::string::npos || colon == std::string::npos || colon < eq) {
          rd.problem(r, "range '" + item + "' is not coord=min:max (degrees)");
          continue;
        }
        CoordinateRange cr;
        cr.coordinate = item.substr(0, eq);
        cr.min = rd.number(r, item.substr(eq + 1, colon - eq - 1), "range min") * kPi / 180;
        cr.max = rd.number(r, item.substr(colon + 1), "range max") * kPi / 180;
        j.ranges.push_back(cr);
      }
    }
    m.bodies.push_back(b);
    m.joints.push_back(j);
  }

  // bones.tsv: body bone...
  for (const Row& r : rd.table("bones.tsv")) {
    const int b = m.findBody(r.tokens[0]);
    if (b < 0) {
      rd.problem(r, "unknown body '" + r.tokens[0] + "'");
      continue;
    }
    m.bodies[b].bones.insert(m.bodies[b].bones.end(), r.tokens.begin() + 1, r.tokens.end());
  }
  // geometry.tsv: body shape size pos
  for (const Row& r : rd.table("geometry.tsv")) {
    if (!rd.enough(r, 4, "body shape size pos")) continue;
    const int b = m.findBody(r.tokens[0]);
    if (b < 0) {
      rd.problem(r, "unknown body '" + r.tokens[0] + "'");
      continue;
    }
    Geometry g;
    const std::string& s = r.tokens[1];
    size_t n = 0;
    if (s == "sphere") {
      g.shape = Geometry::Shape::Sphere;
      n = 1;
    } else if (s == "capsule") {
      g.shape = Geometry::Shape::Capsule;
      n = 2;
    } else if (s == "cylinder") {
      g.shape = Geometry::Shape::Cylinder;
      n = 2;
    } else if (s == "box") {
      g.shape = Geometry::Shape::Box;
      n = 3;
    } else if (s == "ellipsoid") {
      g.shape = Geometry::Shape::Ellipsoid;
      n = 3;
    } else {
      rd.problem(r, "unknown shape '" + s + "'");
      continue;
    }
    const std::vector<double> size = rd.numbers(r, r.tokens[2], n, "size");
    for (size_t i = 0; i < n; ++i) g.size_m[i] = size[i];
    g.pose.position_m = rd.vec3(r, r.tokens[3], "pos");
    m.bodies[b].geometry.push_back(g);
  }
  // virtual_links.tsv: name parent pos (in the parent's frame)
  for (const Row& r : rd.table("virtual_links.tsv")) {
    if (!rd.enough(r, 3, "name parent pos")) continue;
    VirtualLink v;
    v.name = r.tokens[0];
    v.parent = r.tokens[1];
    v.default_pose.position_m = rd.vec3(r, r.tokens[2], "pos");
    v.where = {r.file, r.line};
    const auto p = origin.find(v.parent);
    if (p == origin.end())
      rd.problem(r, "unknown parent body '" + v.parent + "'");
    else
      origin[v.name] = p->second + v.default_pose.position_m;
    m.virtual_links.push_back(v);
  }

  // wires_*.tsv: kind name [key=value]... point...; point = body:x,y,z or body:x,y,z~x,y,z
  std::vector<std::string> wire_tables;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(directory, ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("wires_", 0) == 0 && e.path().extension() == ".tsv") wire_tables.push_back(f);
  }
  std::sort(wire_tables.begin(), wire_tables.end());
  auto neutral = [&](const AttachmentPoint& p) -> Vec3 {
    const auto o = origin.find(p.body);
    return o == origin.end() ? p.position_m : Vec3(o->second + p.position_m);
  };
  for (const std::string& table : wire_tables) {
    for (const Row& r : rd.table(table)) {
      if (!rd.enough(r, 4, "kind name [key=value...] point point...")) continue;
      const std::string& kind = r.tokens[0];
      std::map<std::string, std::string> keys;
      const std::vector<std::string> pts = splitKeys(r, 2, keys);
      int parts = 1;
      if (keys.count("parts")) parts = static_cast<int>(rd.number(r, keys["parts"], "parts"));
      if (parts < 1) {
        rd.problem(r, "parts must be >= 1");
        parts = 1;
      }
      // Points: ends of the fan line.
      std::vector<std::string> bodies;
      std::vector<Vec3> a, b;
      for (const std::string& p : pts) {
        const size_t colon = p.find(':');
        if (colon == std::string::npos) {
          rd.problem(r, "point '" + p + "' is not body:x,y,z");
          continue;
        }
        bodies.push_back(p.substr(0, colon));
        const std::string coords = p.substr(colon + 1);
        const size_t tilde = coords.find('~');
        a.push_back(rd.vec3(r, coords.substr(0, tilde), "point"));
        b.push_back(tilde == std::string::npos ? a.back()
                                               : rd.vec3(r, coords.substr(tilde + 1), "point"));
        if (tilde != std::string::npos && parts == 1)
          rd.problem(r, "a fan point (~) needs parts > 1");
      }
      for (int i = 1; i <= parts; ++i) {
        const double s = parts == 1 ? 0.0 : double(i - 1) / double(parts - 1);
        std::vector<AttachmentPoint> points;
        for (size_t k = 0; k < bodies.size(); ++k)
          points.push_back({bodies[k], Vec3(a[k] + s * (b[k] - a[k]))});
        const std::string name = parts == 1 ? r.tokens[1] : partName(r.tokens[1], i);
        double length = 0;
        for (size_t k = 0; k + 1 < points.size(); ++k)
          length += (neutral(points[k + 1]) - neutral(points[k])).norm();
        std::set<std::string> allowed;
        if (kind == "cartilage") {
          allowed = {"k", "damping", "area_m2", "failure_N"};
          Cartilage c;
          c.name = name;
          c.where = {r.file, r.line};
          if (points.size() != 2) {
            rd.problem(r, "a cartilage has exactly two points");
            continue;
          }
          c.a = points[0];
          c.b = points[1];
          if (keys.count("k"))
            c.stiffness_N_per_m = rd.number(r, keys["k"], "k");
          else
            rd.problem(r, "cartilage needs k= (stiffness, N/m)");
          if (keys.count("damping")) c.damping_Ns_per_m = rd.number(r, keys["damping"], "damping");
          if (keys.count("area_m2"))
            c.contact_area_m2 = rd.number(r, keys["area_m2"], "area_m2");
          else
            rd.problem(r, "cartilage needs area_m2= (contact area)");
          c.rest_length_m = length;
          if (keys.count("failure_N"))
            c.failure_load_N = rd.number(r, keys["failure_N"], "failure_N") / parts;
          m.cartilages.push_back(c);
        } else {
          Wire w;
          w.name = name;
          w.where = {r.file, r.line};
          w.points = points;
          // failure_N=: the whole structure's failure load (N), shared evenly by its parts.
          if (keys.count("failure_N"))
            w.failure_load_N = rd.number(r, keys["failure_N"], "failure_N") / parts;
          if (kind == "muscle") {
            w.kind = WireKind::Muscle;
            allowed = {"pcsa_cm2", "parts", "failure_N"};
            if (keys.count("pcsa_cm2"))
              w.max_isometric_force_N =
                  rd.number(r, keys["pcsa_cm2"], "pcsa_cm2") * 1e-4 * specific_tension_Pa / parts;
            else
              rd.problem(r, "muscle needs pcsa_cm2= (physiological cross-section, cm^2)");
            w.slack_length_m = length;
          } else if (kind == "tendon") {
            w.kind = WireKind::Tendon;
            allowed = {"muscle", "parts", "failure_N"};
            if (keys.count("muscle"))
              w.muscle = parts == 1 ? keys["muscle"] : partName(keys["muscle"], i);
            w.slack_length_m = length;
          } else if (kind == "ligament") {
            w.kind = WireKind::Ligament;
            allowed = {"parts", "slack_ratio", "failure_N"};
            // slack_ratio= overrides the model's ligament_slack_ratio for this ligament.
            const double ratio = keys.count("slack_ratio")
                                     ? rd.number(r, keys["slack_ratio"], "slack_ratio")
                                     : ligament_slack_ratio;
            if (!(ratio > 0))
              rd.problem(r, "slack_ratio must be > 0 (slack length / neutral length)");
            w.slack_length_m = length * ratio;
          } else {
            rd.problem(r, "unknown kind '" + kind + "' (muscle, tendon, ligament, cartilage)");
            break;
          }
          m.wires.push_back(w);
        }
        if (i == 1) {
          allowed.insert("parts");
          for (const auto& kv : keys)
            if (!allowed.count(kv.first))
              rd.problem(r, "unknown key '" + kv.first + "' for a " + kind);
        }
      }
    }
  }

  // markers.tsv: name body pos mirror(yes|no)
  std::vector<Marker> midline_mirrors;
  for (const Row& r : rd.table("markers.tsv")) {
    if (!rd.enough(r, 4, "name body pos mirror")) continue;
    Marker k;
    k.name = r.tokens[0];
    k.body = r.tokens[1];
    k.position_m = rd.vec3(r, r.tokens[2], "pos");
    k.where = {r.file, r.line};
    m.markers.push_back(k);
    if (r.tokens[3] == "yes") {
      if (hasSuffix(k.body, "_r"))
        rd.problem(r, "markers on right-side bodies are mirrored anyway: use 'no'");
      midline_mirrors.push_back(mirrorMarker(k, MirrorNames{}));
    } else if (r.tokens[3] != "no")
      rd.problem(r, "mirror must be yes or no");
  }
  m.markers.insert(m.markers.end(), midline_mirrors.begin(), midline_mirrors.end());

  // contacts.tsv (optional): name body pos -- floor contact points (right side; mirrored).
  for (const Row& r : rd.table("contacts.tsv", false)) {
    if (!rd.enough(r, 3, "name body pos")) continue;
    if (r.tokens.size() > 3) rd.problem(r, "expected 3 columns (name body pos), got more");
    ContactPoint p;
    p.name = r.tokens[0];
    p.body = r.tokens[1];
    p.position_m = rd.vec3(r, r.tokens[2], "pos");
    p.where = {r.file, r.line};
    if (hasSuffix(p.body, "_l"))
      rd.problem(r, "contact points on left-side bodies are made by mirroring the right side");
    m.contact_points.push_back(p);
  }

  // joint_limits.tsv (optional): anatomical joint limits in joint angles, degrees.
  //   joint sequence angle name range(min:max|-) coupled(qN=by:min:max,...|-)
  //   joint source text...
  for (const Row& r : rd.table("joint_limits.tsv", false)) {
    if (!rd.enough(r, 3, "joint sequence angle name range coupled, or joint source text")) continue;
    const auto& t = r.tokens;
    int li = m.findJointLimit(t[0]);
    if (li < 0) {
      JointLimit l;
      l.joint = t[0];
      l.where = {r.file, r.line};
      l.sequence.clear();
      m.joint_limits.push_back(l);
      li = static_cast<int>(m.joint_limits.size()) - 1;
    }
    JointLimit& l = m.joint_limits[li];
    if (t[1] == "source") {
      for (size_t i = 2; i < t.size(); ++i) l.source += (l.source.empty() ? "" : " ") + t[i];
      continue;
    }
    if (!rd.enough(r, 6, "joint sequence angle name range coupled")) continue;
    if (l.sequence.empty())
      l.sequence = t[1];
    else if (l.sequence != t[1])
      rd.problem(
          r, "sequence '" + t[1] + "' differs from the joint's first row ('" + l.sequence + "')");
    const double n = rd.number(r, t[2], "angle");
    if (n != 1 && n != 2 && n != 3) {
      rd.problem(r, "angle '" + t[2] + "' is not 1, 2 or 3");
      continue;
    }
    const int angle = static_cast<int>(n) - 1;
    const double deg = kPi / 180;
    JointAngleRange ar;
    ar.angle = angle;
    ar.name = t[3] == "-" ? "" : t[3];
    if (t[4] != "-") {
      const size_t colon = t[4].find(':');
      if (colon == std::string::npos)
        rd.problem(r, "range '" + t[4] + "' is not min:max (degrees) or -");
      else {
        ar.min_rad = rd.number(r, t[4].substr(0, colon), "range min") * deg;
        ar.max_rad = rd.number(r, t[4].substr(colon + 1), "range max") * deg;
      }
    }
    l.ranges.push_back(ar);
    if (t[5] != "-") {
      const size_t eq = t[5].find('=');
      const std::string by = eq == std::string::npos ? "" : t[5].substr(0, eq);
      if (by != "q1" && by != "q2" && by != "q3") {
        rd.problem(r,
                   "coupled '" + t[5] + "' is not qN=by:min:max,... (N = 1, 2, 3; degrees) or -");
        continue;
      }
      JointAngleCoupling c;
      c.angle = angle;
      c.by = by[1] - '1';
      std::string item;
      std::istringstream ss(t[5].substr(eq + 1));
      while (std::getline(ss, item, ',')) {
        const std::vector<double> v = [&] {
          std::vector<double> out;
          std::string x;
          std::istringstream s2(item);
          while (std::getline(s2, x, ':')) out.push_back(rd.number(r, x, "coupled point"));
          return out;
        }();
        if (v.size() != 3) {
          rd.problem(r, "coupled point '" + item + "' is not by:min:max (degrees)");
          continue;
        }
        c.by_rad.push_back(v[0] * deg);
        c.min_rad.push_back(v[1] * deg);
        c.max_rad.push_back(v[2] * deg);
      }
      l.couplings.push_back(c);
    }
  }
  for (const JointLimit& l : m.joint_limits)
    if (l.sequence.empty())
      rd.problem(l.where.file, l.where.line, "joint_limit", l.joint,
                 "has no angle rows (only a source row)");

  if (!rd.problems().empty()) throw InputError(rd.problems());
  // The left side (joint limits included) is the mirror image of the right.
  m = mirrorSide(m, MirrorNames{});
  std::vector<Diagnostic> problems = validate(m);
  if (!problems.empty()) throw InputError(problems);
  return m;
}

std::string generateModelXml(const std::string& directory) {
  const Model m = generateModelFromTables(directory);
  const std::string header_path = (std::filesystem::path(directory) / "header.txt").string();
  std::ifstream in(header_path);
  if (!in) throw std::runtime_error("cannot read '" + header_path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string header = ss.str();
  if (header.find("--") != std::string::npos)
    throw std::runtime_error("'" + header_path +
                             "' contains '--', which an XML comment cannot hold");
  while (!header.empty() && (header.back() == '\n' || header.back() == ' ')) header.pop_back();
  std::string xml = writeModel(m);
  if (xml.rfind("<?xml", 0) == 0) xml.erase(0, xml.find('\n') + 1);
  return "<!--\n" + header + "\n-->\n" + xml;
}

}  // namespace somato
