// BVH retargeting onto a model (somato/core/motion/retarget.h, docs/retargeting.md).
#include <somato/core/io/files.h>
#include <somato/core/motion/retarget.h>

#include <somato/core/io/table.h>  // parseDouble, parseVec3
#include <somato/core/io/text.h>
#include <somato/core/model/joint_limit.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace somato {

namespace {

constexpr double kDeg = M_PI / 180.0;

using text::split;  // every field, empty ones included

/// "+X", "-z", "Y" -> axis index and sign.
bool parseAxis(const std::string& s, int& axis, double& sign) {
  std::string t = s;
  sign = 1;
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) {
    sign = t[0] == '-' ? -1 : 1;
    t = t.substr(1);
  }
  if (t.size() != 1) return false;
  const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(t[0])));
  if (c < 'x' || c > 'z') return false;
  axis = c - 'x';
  return true;
}

/// "x:-90,y:10" (degrees) -> Rx(-90) * Ry(10); "none" -> identity.
bool parseRotation(const std::string& s, Eigen::Matrix3d& R, std::string& why) {
  R.setIdentity();
  if (s == "none") return true;
  for (const std::string& part : split(s, ',')) {
    const auto colon = part.find(':');
    int axis;
    double sign, deg;
    if (colon == std::string::npos || !parseAxis(part.substr(0, colon), axis, sign) ||
        (part[0] == '+' || part[0] == '-')) {
      why = "rotation '" + part + "': expected <axis>:<degrees> with axis x, y or z";
      return false;
    }
    if (!parseDouble(part.substr(colon + 1), deg) || !std::isfinite(deg)) {
      why = "rotation '" + part + "': '" + part.substr(colon + 1) + "' is not a number";
      return false;
    }
    R = R * Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
  }
  return true;
}

Eigen::Matrix3d rot(const Vec3& r) { return rotationFromVector(r); }

}  // namespace

void linkPoses(const Topology& topo, const Eigen::VectorXd& q, std::vector<Eigen::Matrix3d>& R_GL,
               std::vector<Eigen::Vector3d>& p_GL) {
  const size_t n = topo.links.size();
  R_GL.resize(n);
  p_GL.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Link& L = topo.links[i];
    Eigen::Matrix3d R_GP = Eigen::Matrix3d::Identity();
    Vec3 p_GP = Vec3::Zero();
    if (L.parent >= 0) {
      R_GP = R_GL[L.parent];
      p_GP = p_GL[L.parent];
    }
    const Eigen::Matrix3d R_GF = R_GP * rot(L.X_PF.rotation_rad);
    const Vec3 p_GF = p_GP + R_GP * L.X_PF.position_m;
    Eigen::Matrix3d R_FM = Eigen::Matrix3d::Identity();
    Vec3 p_FM = Vec3::Zero();
    switch (L.type) {
      case JointType::Free:
        R_FM = rot(q.segment<3>(L.coord_offset));
        p_FM = q.segment<3>(L.coord_offset + 3);
        break;
      case JointType::Ball:
        R_FM = rot(q.segment<3>(L.coord_offset));
        break;
      case JointType::Pin:
        R_FM = Eigen::AngleAxisd(q[L.coord_offset], L.pin_axis_F).toRotationMatrix();
        break;
      case JointType::Weld:
        break;
      case JointType::Custom:  // the Retargeter rejects such models
        throw std::invalid_argument("linkPoses: joint '" + L.joint_name +
                                    "' is a custom joint (not supported)");
    }
    const Eigen::Matrix3d R_GM = R_GF * R_FM;
    const Vec3 p_GM = p_GF + R_GF * p_FM;
    R_GL[i] = R_GM * rot(L.X_LM.rotation_rad).transpose();
    p_GL[i] = p_GM - R_GL[i] * L.X_LM.position_m;
  }
}

double twistAngle(const Eigen::Matrix3d& R, const Eigen::Vector3d& axis_unit) {
  Eigen::Quaterniond q(R);
  q.normalize();
  const double along = q.vec().dot(axis_unit);
  double angle = 2.0 * std::atan2(along, q.w());
  if (angle > M_PI) angle -= 2 * M_PI;
  if (angle <= -M_PI) angle += 2 * M_PI;
  return angle;
}

RetargetMap parseRetargetMap(const std::string& text, const std::string& file) {
  RetargetMap map;
  map.path = file;
  std::vector<Diagnostic> problems;
  auto bad = [&](int line, const std::string& what) {
    problems.push_back({file, line, "", "", what});
  };
  bool have_axes = false, have_unit = false;
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  while (std::getline(in, raw)) {
    ++line;
    const auto hash = raw.find('#');
    if (hash != std::string::npos) raw.erase(hash);
    std::istringstream ls(raw);
    std::vector<std::string> tok;
    for (std::string t; ls >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    const std::string& key = tok[0];
    if (key == "axes") {
      if (tok.size() != 4) {
        bad(line,
            "axes: expected three axes (the BVH axis along the model's X, Y, Z), e.g. 'axes +Z +Y "
            "-X'");
        continue;
      }
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      bool ok = true;
      for (int i = 0; i < 3; ++i) {
        int axis;
        double sign;
        if (!parseAxis(tok[i + 1], axis, sign)) {
          bad(line, "axes: '" + tok[i + 1] + "' is not an axis (+X, -X, +Y, -Y, +Z, -Z)");
          ok = false;
          break;
        }
        C(i, axis) = sign;
      }
      if (!ok) continue;
      if (std::abs(std::abs(C.determinant()) - 1) > 1e-12)
        bad(line, "axes: an axis is used twice");
      else if (C.determinant() < 0)
        bad(line, "axes: the axes form a left-handed frame (a reflection); flip the sign of one");
      else {
        map.C = C;
        have_axes = true;
      }
    } else if (key == "unit") {
      double u;
      if (tok.size() != 2 || !parseDouble(tok[1], u) || !(u > 0) || !std::isfinite(u))
        bad(line, "unit: expected one positive number (metres per BVH length unit)");
      else {
        map.unit_m = u;
        have_unit = true;
      }
    } else if (key == "first_frame") {
      double f;
      if (tok.size() != 2 || !parseDouble(tok[1], f) || f < 0 || f != std::floor(f) || f > 1e9)
        bad(line, "first_frame: expected one integer >= 0 (a BVH frame index, 0-based)");
      else
        map.first_frame = static_cast<int>(f);
    } else if (key == "root") {
      if (tok.size() < 3) {
        bad(line,
            "root: expected 'root <bvh joint> <model free joint> [origin=J,..] [scale=S] "
            "[offset=x,y,z]'");
        continue;
      }
      if (map.root_line)
        bad(line, "root: given twice (first on line " + std::to_string(map.root_line) + ")");
      map.root_bvh = tok[1];
      map.root_joint = tok[2];
      map.root_line = line;
      for (size_t i = 3; i < tok.size(); ++i) {
        const auto eq = tok[i].find('=');
        const std::string k = tok[i].substr(0, eq),
                          v = eq == std::string::npos ? "" : tok[i].substr(eq + 1);
        if (k == "origin" && !v.empty()) {
          map.root_origin = split(v, ',');
        } else if (k == "scale") {
          if (!parseDouble(v, map.root_scale) || !(map.root_scale > 0) ||
              !std::isfinite(map.root_scale))
            bad(line, "root: scale='" + v + "' is not a positive number");
        } else if (k == "offset") {
          if (!parseVec3(v, map.root_offset_m))
            bad(line, "root: offset='" + v + "' is not x,y,z (m)");
        } else {
          bad(line, "root: unknown key '" + tok[i] + "' (origin=, scale=, offset=)");
        }
      }
    } else if (key == "body") {
      if (tok.size() < 3) {
        bad(line, "body: expected 'body <model body> <bvh joint> [rest=..] [spread=..] [keep=..]'");
        continue;
      }
      RetargetBody b;
      b.body = tok[1];
      b.bvh_joint = tok[2];
      b.line = line;
      for (const RetargetBody& o : map.bodies)
        if (o.body == b.body)
          bad(line, "body '" + b.body + "' is mapped twice (first on line " +
                        std::to_string(o.line) + ")");
      for (size_t i = 3; i < tok.size(); ++i) {
        const auto eq = tok[i].find('=');
        const std::string k = tok[i].substr(0, eq),
                          v = eq == std::string::npos ? "" : tok[i].substr(eq + 1);
        std::string why;
        if (k == "rest") {
          if (!parseRotation(v, b.R_rest, why)) bad(line, "body '" + b.body + "': rest: " + why);
        } else if (k == "spread") {
          if (v == "even") {
            b.spread = SpreadMode::Even;
          } else if (v == "range") {
            b.spread = SpreadMode::Range;
          } else {
            b.spread = SpreadMode::Weights;
            for (const std::string& p : split(v, ',')) {
              const auto c = p.find(':');
              double w;
              if (c == std::string::npos || c == 0 || !parseDouble(p.substr(c + 1), w) ||
                  !std::isfinite(w) || w < 0) {
                bad(line, "body '" + b.body + "': spread: '" + p +
                              "' is not <joint>:<weight >= 0> (or use even, range)");
                continue;
              }
              b.weights.push_back({p.substr(0, c), w});
            }
          }
        } else if (k == "align") {
          const auto c = v.find(':');
          if (c == std::string::npos || c == 0 || c + 1 == v.size()) {
            bad(line, "body '" + b.body + "': align='" + v +
                          "': expected <model body>:<bvh joint>[/end]");
          } else {
            b.align_body = v.substr(0, c);
            b.align_bvh = v.substr(c + 1);
            const std::string end = "/end";
            if (b.align_bvh.size() > end.size() &&
                b.align_bvh.compare(b.align_bvh.size() - end.size(), end.size(), end) == 0) {
              b.align_bvh.resize(b.align_bvh.size() - end.size());
              b.align_end = true;
            }
          }
        } else if (k == "keep") {
          double s;
          if (v == "xyz")
            b.keep_axis = -1;
          else if (!parseAxis(v, b.keep_axis, s) || v[0] == '+' || v[0] == '-')
            bad(line, "body '" + b.body + "': keep='" + v + "': expected x, y, z or xyz");
        } else {
          bad(line, "body '" + b.body + "': unknown key '" + tok[i] +
                        "' (rest=, align=, spread=, keep=)");
        }
      }
      map.bodies.push_back(b);
    } else if (key == "limb") {
      if (tok.size() < 3) {
        bad(line,
            "limb: expected two or more model joints, proximal to distal (e.g. 'limb hip_r knee_r "
            "ankle_r')");
        continue;
      }
      RetargetLimb l;
      l.joints.assign(tok.begin() + 1, tok.end());
      l.line = line;
      map.limbs.push_back(l);
    } else {
      bad(line, "unknown directive '" + key + "' (axes, unit, first_frame, root, body, limb)");
    }
  }
  if (!have_axes && problems.empty()) bad(0, "no 'axes' line");
  if (!have_unit && problems.empty()) bad(0, "no 'unit' line");
  if (!map.root_line && problems.empty()) bad(0, "no 'root' line");
  if (!problems.empty()) throw InputError(std::move(problems));
  return map;
}

RetargetMap readRetargetMap(const std::string& path) {
  return parseRetargetMap(readInputFile(path, "retargeting map"), path);
}

// ---------------------------------------------------------------------------------------

Retargeter::Retargeter(const RetargetMap& map, const BvhFile& bvh, const Model& model,
                       const Topology& topology)
    : map_(map), bvh_(bvh), model_(model), topo_(topology) {
  std::vector<Diagnostic> problems;
  const std::string& file = map.path;
  auto bad = [&](int line, const std::string& what) {
    problems.push_back({file, line, "", "", what});
  };
  auto bvhJoint = [&](const std::string& name, int line) {
    const int j = bvh.findJoint(name);
    if (j < 0) bad(line, "BVH joint '" + name + "' is not in " + bvh.path);
    return j;
  };
  for (const Link& L : topology.links)
    if (L.type == JointType::Custom)
      problems.push_back({model.joints[L.joint].where.file, model.joints[L.joint].where.line,
                          "joint", L.joint_name,
                          "custom joint: BVH retargeting supports models of free, ball, pin and "
                          "weld joints only"});
  if (!problems.empty()) throw InputError(std::move(problems));
  q0_ = defaultCoordinates(model, topology);
  limit_of_link_.assign(topology.links.size(), -1);
  for (size_t l = 0; l < topology.links.size(); ++l) {
    const Link& L = topology.links[l];
    if (!L.is_virtual && L.joint >= 0 && L.type == JointType::Ball)
      limit_of_link_[l] = model.findJointLimit(L.joint_name);
  }

  // Root.
  root_bvh_ = bvhJoint(map.root_bvh, map.root_line);
  for (const std::string& o : map.root_origin) origin_joints_.push_back(bvhJoint(o, map.root_line));
  if (map.root_origin.empty()) origin_joints_.push_back(root_bvh_);
  for (const Link& L : topology.links)
    if (!L.is_virtual && L.joint_name == map.root_joint)
      root_link_ = static_cast<int>(&L - topology.links.data());
  if (root_link_ < 0)
    bad(map.root_line, "root: model joint '" + map.root_joint + "' is not in the model");
  else if (topology.links[root_link_].type != JointType::Free ||
           topology.links[root_link_].parent != -1)
    bad(map.root_line, "root: model joint '" + map.root_joint + "' is not a free joint to ground");

  // Bodies, in link order.
  const int nl = static_cast<int>(topology.links.size());
  std::vector<int> row_of_link(nl, -1);
  std::vector<int> bvh_of_row(map.bodies.size(), -1);
  for (size_t r = 0; r < map.bodies.size(); ++r) {
    const RetargetBody& b = map.bodies[r];
    const int link = topology.findLink(b.body);
    if (link < 0 || topology.links[link].is_virtual)
      bad(b.line,
          "body '" + b.body + "' is not a body of the model" +
              std::string(link >= 0 ? " (it is a virtual link; inverse dynamics balances those)"
                                    : ""));
    else
      row_of_link[link] = static_cast<int>(r);
    bvh_of_row[r] = bvhJoint(b.bvh_joint, b.line);
  }
  if (root_link_ >= 0 && row_of_link[root_link_] < 0)
    bad(map.root_line, "root: the body moved by '" + map.root_joint + "' (" +
                           topology.links[root_link_].name + ") needs a 'body' line");
  if (!problems.empty()) throw InputError(std::move(problems));

  std::vector<char> claimed(nl, 0);
  for (int link = 0; link < nl; ++link) {
    const int r = row_of_link[link];
    if (r < 0) continue;
    const RetargetBody& b = map.bodies[r];
    Chain c;
    c.body_row = r;
    c.link = link;
    c.bvh_joint = bvh_of_row[r];
    c.R_rest = b.R_rest;
    if (!b.align_body.empty()) {
      const int child = topology.findLink(b.align_body);
      const int cj = bvh.findJoint(b.align_bvh);
      if (child < 0 || child == link || !topology.isAncestorOrSelf(link, child)) {
        bad(b.line, "body '" + b.body + "': align: '" + b.align_body + "' is not a link below '" +
                        b.body + "'");
      } else if (cj < 0) {
        bad(b.line,
            "body '" + b.body + "': align: BVH joint '" + b.align_bvh + "' is not in " + bvh.path);
      } else if (b.align_end && bvh.joints[cj].end_sites.empty()) {
        bad(b.line,
            "body '" + b.body + "': align: BVH joint '" + b.align_bvh + "' has no End Site");
      } else {
        Vec3 d_bvh = b.align_end ? bvh.joints[cj].end_sites[0] : Vec3::Zero();
        int j = cj;
        if (!b.align_end && j == c.bvh_joint) j = -1;
        for (; j >= 0 && j != c.bvh_joint; j = bvh.joints[j].parent) d_bvh += bvh.joints[j].offset;
        if (j != c.bvh_joint && !(b.align_end && cj == c.bvh_joint)) {
          bad(b.line, "body '" + b.body + "': align: BVH joint '" + b.align_bvh +
                          "' is not below '" + b.bvh_joint + "'");
        } else {
          std::vector<Eigen::Matrix3d> R;
          std::vector<Vec3> p;
          linkPoses(topology, q0_, R, p);
          const Vec3 d_model = c.R_rest * (p[child] - p[link]);
          const Vec3 target = map.C * d_bvh;
          if (d_model.norm() < 1e-9 || target.norm() < 1e-12)
            bad(b.line, "body '" + b.body + "': align: a bone of zero length");
          else
            c.R_rest =
                Eigen::Quaterniond::FromTwoVectors(d_model, target).toRotationMatrix() * c.R_rest;
        }
      }
    }
    std::vector<int> up{link};
    int p = topology.links[link].parent;
    while (p >= 0 && row_of_link[p] < 0 && !claimed[p]) {
      up.push_back(p);
      p = topology.links[p].parent;
    }
    c.top = p;
    if (p < 0 && link != root_link_) {
      bad(b.line, "body '" + b.body +
                      "': no mapped ancestor (its chain reaches ground; map the root body)");
      continue;
    }
    for (int l : up) claimed[l] = 1;
    std::string names;
    for (auto it = up.rbegin(); it != up.rend(); ++it) {
      ChainJoint cj;
      cj.link = *it;
      cj.weight = 0;
      cj.w3.setZero();
      c.joints.push_back(cj);
      names += (names.empty() ? "" : ", ") + topology.links[*it].joint_name;
    }
    const Link& own = topology.links[link];
    if (b.keep_axis >= 0 && own.type != JointType::Ball)
      bad(b.line, "body '" + b.body + "': keep= needs a ball joint ('" + own.joint_name + "' is " +
                      toString(own.type) + ")");
    auto movable = [&](const ChainJoint& cj) {
      const JointType t = topology.links[cj.link].type;
      return t == JointType::Ball || t == JointType::Pin;
    };
    if (b.spread == SpreadMode::Weights) {
      double sum = 0;
      for (const auto& [jn, w] : b.weights) {
        bool found = false;
        for (ChainJoint& cj : c.joints)
          if (topology.links[cj.link].joint_name == jn) {
            cj.weight = w;
            found = true;
          }
        if (!found)
          bad(b.line, "body '" + b.body + "': spread: joint '" + jn + "' is not in its chain (" +
                          names + ")");
        sum += w;
      }
      if (std::abs(sum - 1) > 1e-6)
        bad(b.line,
            "body '" + b.body + "': spread weights sum to " + std::to_string(sum) + ", not 1");
    } else {
      int m = 0;
      for (const ChainJoint& cj : c.joints) m += movable(cj);
      for (ChainJoint& cj : c.joints) cj.weight = movable(cj) && m > 0 ? 1.0 / m : 0.0;
    }
    chains_.push_back(c);
  }
  if (!problems.empty()) throw InputError(std::move(problems));

  // Limbs: consecutive ball joints, each the parent joint of the next one's body.
  std::vector<Eigen::Matrix3d> R0;
  std::vector<Vec3> p0;
  linkPoses(topology, q0_, R0, p0);
  auto centre = [&](int l) {  // joint centre (mobilizer frame M origin) at the default pose
    return Vec3(p0[l] + R0[l] * topology.links[l].X_LM.position_m);
  };
  std::vector<char> in_limb(nl, 0);
  for (const RetargetLimb& rl : map.limbs) {
    Limb limb;
    limb.line = rl.line;
    bool ok = true;
    for (const std::string& jn : rl.joints) {
      int link = -1;
      for (int l = 0; l < nl; ++l)
        if (!topology.links[l].is_virtual && topology.links[l].joint_name == jn) link = l;
      if (link < 0) {
        bad(rl.line, "limb: model joint '" + jn + "' is not in the model");
        ok = false;
        continue;
      }
      const Link& L = topology.links[link];
      if (L.type != JointType::Ball) {
        bad(rl.line, "limb: joint '" + jn + "' is " + toString(L.type) + ", not a ball joint");
        ok = false;
      } else if (!limb.links.empty() && ok && L.parent != limb.links.back()) {
        bad(rl.line, "limb: joint '" + jn + "' does not move a child of the body moved by '" +
                         topology.links[limb.links.back()].joint_name +
                         "' (list consecutive joints, proximal to distal)");
        ok = false;
      } else if (!claimed[link]) {
        bad(rl.line, "limb: joint '" + jn + "' is in no chain (map its body or one below it)");
        ok = false;
      } else if (row_of_link[link] >= 0 && map.bodies[row_of_link[link]].keep_axis >= 0) {
        bad(rl.line, "limb: joint '" + jn + "' has keep= on its body (a limb changes its twist)");
        ok = false;
      } else if (in_limb[link]) {
        bad(rl.line, "limb: joint '" + jn + "' is already in another limb");
        ok = false;
      }
      limb.links.push_back(link);
    }
    if (!ok) continue;
    for (size_t k = 0; k < limb.links.size(); ++k) {
      const int l = limb.links[k];
      in_limb[l] = 1;
      std::vector<std::pair<int, Eigen::Vector2d>> rr;
      static const char* names[3] = {"rx", "ry", "rz"};
      limb.limit.push_back(limit_of_link_[l]);
      if (topology.links[l].joint >= 0 && limit_of_link_[l] < 0)
        for (const CoordinateRange& r : model.joints[topology.links[l].joint].ranges)
          for (int comp = 0; comp < 3; ++comp)
            if (r.coordinate == names[comp]) rr.push_back({comp, Eigen::Vector2d(r.min, r.max)});
      limb.ranges.push_back(rr);
      if (k + 1 < limb.links.size()) {
        const Vec3 d = R0[l].transpose() * (centre(limb.links[k + 1]) - centre(l));
        if (d.norm() < 1e-9) {
          bad(rl.line, "limb: the body moved by '" + topology.links[l].joint_name +
                           "' has no long axis (zero length to the next joint)");
          ok = false;
        }
        limb.axis.push_back(d.normalized());
      }
    }
    if (ok) limbs_.push_back(limb);
  }
  in_limb_.assign(nl, 0);
  for (const Limb& limb : limbs_)
    for (const int l : limb.links) in_limb_[l] = 1;
  if (!problems.empty()) throw InputError(std::move(problems));
}

void Retargeter::redistribute(const Limb& limb, Eigen::Ref<Eigen::VectorXd> q,
                              std::vector<Eigen::Matrix3d>& R_GL) const {
  const size_t n = limb.links.size();
  const int top = topo_.links[limb.links[0]].parent;
  const Eigen::Matrix3d G0 = top < 0 ? Eigen::Matrix3d::Identity() : R_GL[top];
  std::vector<Eigen::Matrix3d> G(n), P(n), M(n);
  for (size_t k = 0; k < n; ++k) {
    const Link& L = topo_.links[limb.links[k]];
    G[k] = R_GL[limb.links[k]];
    P[k] = rot(L.X_PF.rotation_rad);
    M[k] = rot(L.X_LM.rotation_rad);
  }
  const int m = static_cast<int>(n) - 1;  // twist angles, one per intermediate body
  // Joint coordinates for twists theta (rotation vectors, joint frames).
  auto coords = [&](const Eigen::VectorXd& th, std::vector<Vec3>& r) {
    r.resize(n);
    Eigen::Matrix3d A = G0;
    for (size_t k = 0; k < n; ++k) {
      const Eigen::Matrix3d Gk =
          k < n - 1
              ? Eigen::Matrix3d(G[k] * Eigen::AngleAxisd(th[k], limb.axis[k]).toRotationMatrix())
              : G[k];
      r[k] = vectorFromRotation(P[k].transpose() * A.transpose() * Gk * M[k]);
      A = Gk;
    }
  };
  // Residual: how far each ranged component is outside its range shrunk by `margin`,
  // times its weight (components inside their range before: kInsideWeight).
  constexpr double kInsideWeight = 30;
  std::vector<double> weight;
  auto residual = [&](const Eigen::VectorXd& th, double margin, Eigen::VectorXd& e) {
    std::vector<Vec3> r;
    coords(th, r);
    std::vector<double> out;
    auto push = [&](double v, double lo_range, double hi_range) {
      const double shrink = std::min(margin, 0.25 * (hi_range - lo_range));
      const double lo = lo_range + shrink, hi = hi_range - shrink;
      const double w = weight.empty() ? 1.0 : weight[out.size()];
      out.push_back(w * (v < lo ? v - lo : v > hi ? v - hi : 0.0));
    };
    for (size_t k = 0; k < n; ++k) {
      if (limb.limit[k] >= 0) {  // anatomical limit: its joint angles
        const JointLimit& jl = model_.joint_limits[limb.limit[k]];
        const JointAngles a = jointAngles(jl, rot(r[k]));
        JointAngles lo, hi;
        bool limited[3];
        jointAngleRanges(jl, a, &lo, &hi, limited);
        for (int i = 0; i < 3; ++i)
          if (limited[i]) push(a[i], lo[i], hi[i]);
        continue;
      }
      for (const auto& [comp, mm] : limb.ranges[k]) push(r[k][comp], mm[0], mm[1]);
    }
    e = Eigen::Map<Eigen::VectorXd>(out.data(), static_cast<Eigen::Index>(out.size()));
  };
  Eigen::VectorXd th = Eigen::VectorXd::Zero(m), e;
  residual(th, 0.0, e);
  if (e.squaredNorm() == 0) return;  // already inside every range: nothing changes
  const Eigen::VectorXd e_start = e;
  for (Eigen::Index i = 0; i < e.size(); ++i) weight.push_back(e[i] == 0 ? kInsideWeight : 1.0);
  // Damped Gauss-Newton on the twists against the ranges shrunk by a small margin, so the
  // result is strictly inside when the limb can reach it; starts at zero twist and stops as
  // soon as the residual vanishes (the smallest redistribution that does it).
  const double margin = 0.25 * kDeg, h = 1e-7;
  residual(th, margin, e);
  double cost = e.squaredNorm(), mu = 1e-6;
  for (int it = 0; it < 60 && cost > 0; ++it) {
    Eigen::MatrixXd J(e.size(), m);
    for (int j = 0; j < m; ++j) {
      Eigen::VectorXd tp = th, tm = th, ep, em;
      tp[j] += h;
      tm[j] -= h;
      residual(tp, margin, ep);
      residual(tm, margin, em);
      J.col(j) = (ep - em) / (2 * h);
    }
    const Eigen::MatrixXd H = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * e;
    bool improved = false;
    for (int tries = 0; tries < 30 && !improved; ++tries) {
      const Eigen::VectorXd step = -(H + mu * Eigen::MatrixXd::Identity(m, m)).ldlt().solve(g);
      Eigen::VectorXd t2 = th + step, e2;
      for (int j = 0; j < m; ++j) t2[j] = std::max(-M_PI, std::min(M_PI, t2[j]));
      residual(t2, margin, e2);
      if (e2.squaredNorm() < cost) {
        th = t2;
        e = e2;
        cost = e2.squaredNorm();
        mu = std::max(1e-9, mu * 0.3);
        improved = true;
      } else {
        mu *= 10;
      }
    }
    if (!improved) break;
  }
  // Never push a component that was inside its range outside it: when the optimum does,
  // go back along the twists (bisection on the fraction t of th) to where none is, and keep
  // the twists only if they reduce the violation of the true ranges.
  weight.clear();
  auto acceptable = [&](const Eigen::VectorXd& t2, double& viol) {
    Eigen::VectorXd e2;
    residual(t2, 0.0, e2);
    viol = e2.squaredNorm();
    for (Eigen::Index i = 0; i < e2.size(); ++i)
      if (e_start[i] == 0 && e2[i] != 0) return false;
    return true;
  };
  double viol = 0;
  if (!acceptable(th, viol)) {
    double lo = 0, hi = 1;
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (lo + hi);
      (acceptable(mid * th, viol) ? lo : hi) = mid;
    }
    th *= lo;
    acceptable(th, viol);
  }
  if (!(viol < e_start.squaredNorm())) return;
  std::vector<Vec3> r;
  coords(th, r);
  for (size_t k = 0; k < n; ++k) {
    const Link& L = topo_.links[limb.links[k]];
    q.segment<3>(L.coord_offset) = r[k];
    if (k < n - 1)
      R_GL[limb.links[k]] = G[k] * Eigen::AngleAxisd(th[k], limb.axis[k]).toRotationMatrix();
  }
}

void Retargeter::clampLimb(const Limb& limb, Eigen::Ref<Eigen::VectorXd> q,
                           std::vector<Eigen::Matrix3d>& R_GL) const {
  // Each joint into its limit; the link orientations below the first clamped joint follow
  // (a later limb may start below this one). Nothing changes when every joint is inside.
  bool moved = false;
  for (const int link : limb.links) {
    const Link& L = topo_.links[link];
    const Vec3 before = q.segment<3>(L.coord_offset);
    clampCoordinates(link, q);
    moved = moved || q.segment<3>(L.coord_offset) != before;
    if (!moved) continue;
    const Eigen::Matrix3d A = L.parent < 0 ? Eigen::Matrix3d::Identity() : R_GL[L.parent];
    R_GL[link] = A * rot(L.X_PF.rotation_rad) * rot(q.segment<3>(L.coord_offset)) *
                 rot(L.X_LM.rotation_rad).transpose();
  }
}

void Retargeter::clampCoordinates(int link, Eigen::Ref<Eigen::VectorXd> q) const {
  const Link& L = topo_.links[link];
  if (L.joint < 0) return;
  if (limit_of_link_[link] >= 0) {  // anatomical limit in place of the box ranges
    const JointLimit& jl = model_.joint_limits[limit_of_link_[link]];
    auto r = q.segment<3>(L.coord_offset);
    const JointAngles a = jointAngles(jl, rot(r));
    const JointAngles c = clampJointAngles(jl, a);
    if (c != a) r = vectorFromRotation(rotationFromAngles(jl.sequence, c));
    return;
  }
  for (const CoordinateRange& r : model_.joints[L.joint].ranges) {
    const int i = topo_.findCoordinate(L.joint_name + "." + r.coordinate);
    if (i >= 0) q[i] = std::min(std::max(q[i], r.min), r.max);
  }
}

Eigen::VectorXd Retargeter::solve(const BvhPose& pose, bool clamp,
                                  std::vector<Eigen::Matrix3d>& R_GL) const {
  Eigen::VectorXd q = q0_;
  R_GL.assign(topo_.links.size(), Eigen::Matrix3d::Identity());
  const Eigen::Matrix3d& C = map_.C;
  for (const Chain& c : chains_) {
    const RetargetBody& b = map_.bodies[c.body_row];
    const Eigen::Matrix3d T = C * pose.R_GJ[c.bvh_joint] * C.transpose() * c.R_rest;
    Eigen::Matrix3d A = c.top < 0 ? Eigen::Matrix3d::Identity() : R_GL[c.top];
    const Vec3 r = vectorFromRotation(A.transpose() * T);
    // Range mode: per-component weights from the ranges on the side of r's sign.
    std::vector<Vec3> w3(c.joints.size(), Vec3::Zero());
    // Range mode also caps each intermediate joint's share at its range (rad, >= 0).
    std::vector<Vec3> cap3(c.joints.size(),
                           Vec3::Constant(std::numeric_limits<double>::infinity()));
    if (b.spread == SpreadMode::Range) {
      for (int comp = 0; comp < 3; ++comp) {
        static const char* names[3] = {"rx", "ry", "rz"};
        double total = 0;
        int balls = 0;
        bool all = true;
        std::vector<double> cap(c.joints.size(), 0.0);
        for (size_t k = 0; k < c.joints.size(); ++k) {
          const Link& L = topo_.links[c.joints[k].link];
          if (L.type != JointType::Ball) continue;
          ++balls;
          bool has = false;
          for (const CoordinateRange& rr : model_.joints[L.joint].ranges)
            if (rr.coordinate == names[comp]) {
              cap[k] = std::max(0.0, r[comp] >= 0 ? rr.max : -rr.min);
              cap3[k][comp] = cap[k];
              has = true;
            }
          all = all && has;
          total += cap[k];
        }
        for (size_t k = 0; k < c.joints.size(); ++k) {
          if (topo_.links[c.joints[k].link].type != JointType::Ball) continue;
          w3[k][comp] = all && total > 0 ? cap[k] / total : 1.0 / balls;
        }
      }
    }
    for (size_t k = 0; k < c.joints.size(); ++k) {
      const int link = c.joints[k].link;
      const Link& L = topo_.links[link];
      const Eigen::Matrix3d P = rot(L.X_PF.rotation_rad), M = rot(L.X_LM.rotation_rad);
      Eigen::Matrix3d F;
      if (k + 1 == c.joints.size()) {
        F = (A * P).transpose() * T * M;  // the exact remainder
      } else {
        Vec3 rk = b.spread == SpreadMode::Range ? Vec3(r.cwiseProduct(w3[k]))
                                                : Vec3(c.joints[k].weight * r);
        // When the chain's own joint has an anatomical limit (it is judged by that, not by its
        // box), the joints above it stop at their ranges and it takes the rest.
        if (b.spread == SpreadMode::Range && limit_of_link_[c.joints.back().link] >= 0)
          for (int comp = 0; comp < 3; ++comp)
            rk[comp] = std::copysign(
                std::min(std::abs(rk[comp]), std::max(0.0, cap3[k][comp] - 1e-12)), rk[comp]);
        F = P.transpose() * rot(rk) * P;
      }
      auto seg = q.segment(L.coord_offset, L.coord_count);
      switch (L.type) {
        case JointType::Free:
          seg.head<3>() = vectorFromRotation(F);
          break;
        case JointType::Ball:
          if (link == c.link && b.keep_axis >= 0) {
            seg.setZero();
            seg[b.keep_axis] = twistAngle(F, Vec3::Unit(b.keep_axis));
          } else {
            seg = vectorFromRotation(F);
          }
          break;
        case JointType::Pin:
          seg[0] = twistAngle(F, L.pin_axis_F);
          break;
        case JointType::Weld:
        case JointType::Custom:  // rejected by the constructor
          break;
      }
      // Limb joints are clamped after the limb's redistribution (clampLimb), which may bring
      // them inside; clamping them here would change motions that end inside every range.
      if (clamp && !in_limb_[link]) clampCoordinates(link, q);
      switch (L.type) {
        case JointType::Free:
        case JointType::Ball:
          F = rot(q.segment<3>(L.coord_offset));
          break;
        case JointType::Pin:
          F = Eigen::AngleAxisd(q[L.coord_offset], L.pin_axis_F).toRotationMatrix();
          break;
        case JointType::Weld:
        case JointType::Custom:  // rejected by the constructor
          F.setIdentity();
          break;
      }
      A = A * P * F * M.transpose();
      R_GL[link] = A;
    }
    if (c.link == root_link_) {
      Vec3 o = Vec3::Zero();
      for (int j : origin_joints_) o += pose.p_GJ[j];
      o /= static_cast<double>(origin_joints_.size());
      const Vec3 p_GL = map_.root_offset_m + map_.root_scale * map_.unit_m * (C * o);
      const Link& L = topo_.links[root_link_];
      const Vec3 p_GM = p_GL + R_GL[root_link_] * L.X_LM.position_m;
      q.segment<3>(L.coord_offset + 3) =
          rot(L.X_PF.rotation_rad).transpose() * (p_GM - L.X_PF.position_m);
      if (clamp) clampCoordinates(root_link_, q);
    }
  }
  for (const Limb& limb : limbs_) {
    redistribute(limb, q, R_GL);
    if (clamp) clampLimb(limb, q, R_GL);
  }
  return q;
}

Eigen::VectorXd Retargeter::frame(int f, bool clamp) const {
  BvhPose pose;
  bvhPose(bvh_, f, pose);
  std::vector<Eigen::Matrix3d> R_GL;
  return solve(pose, clamp, R_GL);
}

RetargetResult Retargeter::run(const RetargetOptions& o) const {
  const double dt = bvh_.frame_time_s;
  const int n = bvh_.frames();
  int first = map_.first_frame, last = n - 1;
  if (o.start_s >= 0)
    first = static_cast<int>(std::ceil(o.start_s / dt - 1e-3));  // files round the frame time
  if (o.end_s >= 0) last = std::min(last, static_cast<int>(std::floor(o.end_s / dt + 1e-3)));
  if (first >= n || first > last || last < 0)
    throw std::invalid_argument("the time window selects no frame of " + bvh_.path + " (" +
                                std::to_string(n) + " frames at " + std::to_string(dt) + " s)");
  RetargetResult res;
  const int rows = last - first + 1;
  res.time_s.resize(rows);
  res.q.resize(rows, topo_.ncoord);
  for (const Link& L : topo_.links) {
    if (L.is_virtual) continue;
    for (int i = 0; i < L.coord_count; ++i) {
      res.labels.push_back(topo_.coordinate_names[L.coord_offset + i]);
      res.label_coordinate.push_back(L.coord_offset + i);
    }
  }
  // Ranges per coordinate index.
  struct R {
    int coord;
    double min, max;
  };
  std::vector<R> ranges;
  std::vector<int> limited_links;  // links whose anatomical limit replaces the box ranges
  for (const Link& L : topo_.links) {
    if (L.is_virtual || L.joint < 0) continue;
    const int l = static_cast<int>(&L - topo_.links.data());
    if (limit_of_link_[l] >= 0) {
      limited_links.push_back(l);
      continue;
    }
    for (const CoordinateRange& r : model_.joints[L.joint].ranges) {
      const int i = topo_.findCoordinate(L.joint_name + "." + r.coordinate);
      if (i >= 0) ranges.push_back({i, r.min, r.max});
    }
  }
  BvhPose pose;
  std::vector<Eigen::Matrix3d> R_GL;
  for (int row = 0; row < rows; ++row) {
    const int f = first + row;
    bvhPose(bvh_, f, pose);
    res.time_s[row] = f * dt;
    res.bvh_frame.push_back(f);
    Eigen::VectorXd q = solve(pose, false, R_GL);
    for (const R& r : ranges)
      if (q[r.coord] < r.min || q[r.coord] > r.max)
        res.violations.push_back(
            {row, f * dt, topo_.coordinate_names[r.coord], q[r.coord], r.min, r.max});
    for (int l : limited_links) {
      const JointLimit& jl = model_.joint_limits[limit_of_link_[l]];
      const JointAngles a = jointAngles(jl, rot(q.segment<3>(topo_.links[l].coord_offset)));
      JointAngles lo, hi;
      jointAngleRanges(jl, a, &lo, &hi);
      for (int i = 0; i < 3; ++i)
        if (a[i] < lo[i] || a[i] > hi[i])
          res.violations.push_back(
              {row, f * dt, jl.joint + ":" + jointAngleName(jl, i), a[i], lo[i], hi[i]});
    }
    if (o.clamp) q = solve(pose, true, R_GL);
    res.q.row(row) = q.transpose();
  }
  std::vector<char> used(bvh_.joints.size(), 0);
  // A joint is used when a body takes its orientation or it is an ancestor of one (its
  // rotation is part of the descendant's global orientation).
  for (const Chain& c : chains_)
    for (int j = c.bvh_joint; j >= 0; j = bvh_.joints[j].parent) used[j] = 1;
  for (int j : origin_joints_)
    for (int a = j; a >= 0; a = bvh_.joints[a].parent) used[a] = 1;
  for (size_t j = 0; j < bvh_.joints.size(); ++j) {
    bool rotates = false;
    for (BvhChannel ch : bvh_.joints[j].channels)
      rotates = rotates || ch == BvhChannel::Xrotation || ch == BvhChannel::Yrotation ||
                ch == BvhChannel::Zrotation;
    if (rotates && !used[j]) res.unused_bvh_joints.push_back(bvh_.joints[j].name);
  }
  return res;
}

}  // namespace somato
