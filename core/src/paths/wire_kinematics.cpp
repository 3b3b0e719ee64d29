#include <somato/core/paths/wire_kinematics.h>

#include <somato/core/math/so3.h>
#include <somato/core/model/diagnostics.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <limits>
#include <stdexcept>
#include <unordered_map>

namespace somato {

void PoseGeometry::resize(const Topology& topology) {
  const size_t nl = topology.links.size(), nd = static_cast<size_t>(topology.ndof);
  R_GL.assign(nl, Mat3::Identity());
  p_GL_m.assign(nl, Vec3::Zero());
  dof_axis_G.assign(nd, Vec3::UnitZ());
  joint_origin_G_m.assign(nl, Vec3::Zero());
  dof_prismatic.assign(nd, 0);
  dof_screw.assign(nd, 0);
  dof_linear_G.assign(nd, Vec3::Zero());
  dof_link = topology.dof_link;
  coordinate_values = Eigen::VectorXd::Zero(topology.ncoord);
  for (size_t d = 0; d < nd; ++d) {
    const Link& L = topology.links[topology.dof_link[d]];
    dof_prismatic[d] = (L.type == JointType::Free && int(d) - L.dof_offset >= 3) ? 1 : 0;
    dof_screw[d] = L.type == JointType::Custom ? 1 : 0;
  }
}

int WirePaths::addDynamicPath(const Model& model, const Topology& topology, const Wire& w) {
  bool dynamic = !w.wraps.empty();
  for (const AttachmentPoint& a : w.points)
    dynamic = dynamic || !a.condition_coordinate.empty() || a.moving;
  if (!dynamic) return -1;
  auto fail = [&](const std::string& message) {
    throw InputError({Diagnostic{w.where.file, w.where.line, "wire", w.name, message}});
  };
  // A 1-DOF coordinate (q = value, u = its rate): returns its pose coordinate, writes its DOF.
  auto scalarCoordinate = [&](const std::string& name, const std::string& what, int* dof_out) {
    const int c = topology.findCoordinate(name), dof = topology.findDof(name);
    if (c < 0 || dof < 0)
      fail(what + ": unknown coordinate '" + name + "'" +
           didYouMean(name, topology.coordinate_names));
    const JointType type = topology.links[topology.dof_link[dof]].type;
    if (type != JointType::Pin && type != JointType::Custom)
      fail(what + ": coordinate '" + name +
           "' is not a 1-DOF coordinate (a custom joint's coordinate or '<pin joint>.angle')");
    if (dof_out) *dof_out = dof;
    return c;
  };
  DynamicPath path;
  const int n = static_cast<int>(w.points.size());
  for (int k = 0; k < n; ++k) {
    const AttachmentPoint& a = w.points[k];
    const std::string what = "point " + std::to_string(k + 1);
    PointLaw law;
    if (!a.condition_coordinate.empty()) {
      law.condition_coordinate = scalarCoordinate(a.condition_coordinate, what + " condition", nullptr);
      law.condition_min = a.condition_min;
      law.condition_max = a.condition_max;
      if (!(a.condition_min <= a.condition_max))
        fail(what + ": condition range min > max");
    }
    if (a.moving)
      for (int c = 0; c < 3; ++c) {
        if (a.moving->coordinate[c].empty()) continue;
        int dof = -1;
        law.moving_coordinate[c] =
            scalarCoordinate(a.moving->coordinate[c], what + " moving " + "xyz"[c], &dof);
        law.function[c] = a.moving->function[c];
        law.term[c] = static_cast<int>(term_dof_.size());
        term_dof_.push_back(dof);
      }
    path.laws.push_back(std::move(law));
  }
  for (const WireWrap& ww : w.wraps) {
    const int si = model.findWrapSurface(ww.surface);
    if (si < 0) {
      std::vector<std::string> names;
      for (const WrapSurface& ws : model.wrap_surfaces) names.push_back(ws.name);
      fail("unknown wrap surface '" + ww.surface + "'" + didYouMean(ww.surface, names));
    }
    const WrapSurface& ws = model.wrap_surfaces[si];
    const std::string what = "wrap surface '" + ws.name + "'";
    int s = 0;
    while (s < static_cast<int>(surfaces_.size()) && surfaces_[s].name != ws.name) ++s;
    if (s == static_cast<int>(surfaces_.size())) {
      Surface S;
      S.name = ws.name;
      S.link = topology.findLink(ws.body);
      if (S.link == -2) fail(what + ": unknown body '" + ws.body + "'");
      S.R_LS = rotationFromVector(ws.pose.rotation_rad);
      S.p_LS_m = ws.pose.position_m;
      S.shape.shape = ws.shape;
      S.shape.dimensions_m = ws.dimensions_m;
      if (ws.shape == WrapSurface::Shape::Torus)
        fail(what + " is a torus: wrapping over a torus is not supported");
      const Vec3& d = ws.dimensions_m;
      const bool ok = ws.shape == WrapSurface::Shape::Ellipsoid
                          ? d.minCoeff() > 0 && d.allFinite()
                          : d.x() > 0 && std::isfinite(d.x());
      if (!ok)
        fail(what + ": dimensions must be finite and > 0 m (" +
             (ws.shape == WrapSurface::Shape::Ellipsoid ? "three semi-axes" : "the radius") + ")");
      if (!parseWrapQuadrant(ws.quadrant, S.shape.quadrant_axis, S.shape.quadrant_sign))
        fail(what + ": unknown quadrant '" + ws.quadrant +
             "' (expected all, +x, -x, +y, -y, +z or -z)");
      if (ws.shape == WrapSurface::Shape::Cylinder && S.shape.quadrant_axis == 2)
        fail(what + ": quadrant '" + ws.quadrant + "' is along the cylinder's axis (use x or y)");
      surfaces_.push_back(std::move(S));
    }
    PathWrap pw;
    pw.surface = s;
    pw.begin = ww.range_begin < 0 ? 0 : ww.range_begin;
    pw.end = ww.range_end < 0 ? n - 1 : ww.range_end;
    if (pw.begin >= n || pw.end >= n || pw.begin >= pw.end)
      fail("wrap over '" + ws.name + "': range " + std::to_string(ww.range_begin) + " " +
           std::to_string(ww.range_end) + " is not a segment range of the path's " +
           std::to_string(n) + " points (0-based, -1 = the ends)");
    path.wraps.push_back(pw);
  }
  dynamic_paths_.push_back(std::move(path));
  return static_cast<int>(dynamic_paths_.size()) - 1;
}

WirePaths::WirePaths(const Model& model, const Topology& topology) : ndof_(topology.ndof) {
  auto resolve = [&](const std::string& owner, const AttachmentPoint& a) {
    const int link = topology.findLink(a.body);
    if (link == -2)
      throw std::invalid_argument("path '" + owner + "': unknown body '" + a.body + "'");
    return Point{link, a.position_m};
  };
  term_offset_.assign(1, 0);
  for (const Wire& w : model.wires) {
    names_.push_back(w.name);
    std::vector<Point> pts;
    for (const AttachmentPoint& a : w.points) pts.push_back(resolve(w.name, a));
    points_.push_back(std::move(pts));
    dynamic_.push_back(addDynamicPath(model, topology, w));
    term_offset_.push_back(static_cast<int>(term_dof_.size()));
  }
  for (const Cartilage& c : model.cartilages) {
    names_.push_back(c.name);
    points_.push_back({resolve(c.name, c.a), resolve(c.name, c.b)});
    for (const AttachmentPoint* a : {&c.a, &c.b})
      if (!a->condition_coordinate.empty() || a->moving)
        throw InputError({Diagnostic{c.where.file, c.where.line, "cartilage", c.name,
                                     "a cartilage's points cannot be conditional or moving"}});
    dynamic_.push_back(-1);
    term_offset_.push_back(static_cast<int>(term_dof_.size()));
  }
  term_value_.assign(term_dof_.size(), 0);
  point_offset_.assign(1, 0);
  for (size_t i = 0; i < points_.size(); ++i) {
    const int d = dynamic_[i];
    const int wraps = d < 0 ? 0 : static_cast<int>(dynamic_paths_[d].wraps.size());
    point_offset_.push_back(point_offset_.back() + int(points_[i].size()) + 2 * wraps);
  }

  dof_kind_.resize(ndof_);
  for (int d = 0; d < ndof_; ++d) {
    const Link& L = topology.links[topology.dof_link[d]];
    dof_kind_[d] = L.type == JointType::Custom                        ? 2
                   : (L.type == JointType::Free && d - L.dof_offset >= 3) ? 0
                                                                          : 1;
  }

  const int npaths = size();
  links_.resize(npaths);
  point_slot_.resize(npaths);
  slot_of_point_.resize(npaths);
  std::vector<int> row_nnz(npaths, 0);
  std::vector<std::vector<int>> row_cols(npaths);
  for (int i = 0; i < npaths; ++i) {
    const auto& pts = points_[i];
    // The links whose motion moves the path: its points' and its wrap surfaces' links.
    std::vector<int> moved;
    for (const Point& p : pts) moved.push_back(p.link);
    if (dynamic_[i] >= 0)
      for (const PathWrap& w : dynamic_paths_[dynamic_[i]].wraps)
        moved.push_back(surfaces_[w.surface].link);
    int lca = moved.empty() ? -1 : moved[0];
    for (int l : moved) lca = topology.commonAncestor(lca, l);
    // Links strictly below the common ancestor on the way to each point's link.
    std::vector<int> set;
    for (int l : moved)
      for (int k = l; k != lca && k >= 0; k = topology.links[k].parent)
        if (std::find(set.begin(), set.end(), k) == set.end()) set.push_back(k);
    std::sort(set.begin(), set.end());  // ascending: parents first, columns ascending
    for (int k : set)
      for (int d = 0; d < topology.links[k].dof_count; ++d)
        row_cols[i].push_back(topology.links[k].dof_offset + d);
    // Moving-point coordinates' DOFs outside those links: columns of their own.
    std::vector<int> term_only;
    for (int t = term_offset_[i]; t < term_offset_[i + 1]; ++t)
      if (std::find(row_cols[i].begin(), row_cols[i].end(), term_dof_[t]) == row_cols[i].end() &&
          std::find(term_only.begin(), term_only.end(), term_dof_[t]) == term_only.end())
        term_only.push_back(term_dof_[t]);
    row_cols[i].insert(row_cols[i].end(), term_only.begin(), term_only.end());
    std::sort(row_cols[i].begin(), row_cols[i].end());
    auto valueOf = [&](int dof) {
      return static_cast<int>(std::lower_bound(row_cols[i].begin(), row_cols[i].end(), dof) -
                              row_cols[i].begin());
    };
    std::unordered_map<int, int> value_offset;
    for (int k : set) value_offset[k] = valueOf(topology.links[k].dof_offset);
    for (int t = term_offset_[i]; t < term_offset_[i + 1]; ++t)
      term_value_[t] = valueOf(term_dof_[t]);
    for (int dof : term_only)
      dynamic_paths_[dynamic_[i]].term_only_values.push_back(valueOf(dof));
    row_nnz[i] = static_cast<int>(row_cols[i].size());
    // Deepest first for the accumulation.
    std::vector<int> order(set.rbegin(), set.rend());
    std::unordered_map<int, int> slot;
    for (size_t s = 0; s < order.size(); ++s) slot[order[s]] = static_cast<int>(s);
    for (int k : order) {
      const Link& L = topology.links[k];
      auto ps = slot.find(L.parent);
      links_[i].push_back(PathLink{k, ps == slot.end() ? -1 : ps->second, L.dof_offset, L.dof_count,
                                   value_offset[k]});
    }
    for (const Point& p : pts) {
      auto s = slot.find(p.link);
      point_slot_[i].push_back(PathPoint{s == slot.end() ? -1 : s->second});
      slot_of_point_[i].push_back(point_slot_[i].back().slot);
    }
    if (dynamic_[i] >= 0)
      for (PathWrap& w : dynamic_paths_[dynamic_[i]].wraps) {
        auto s = slot.find(surfaces_[w.surface].link);
        w.slot = s == slot.end() ? -1 : s->second;
      }
    max_links_ = std::max<int>(max_links_, static_cast<int>(order.size()));
  }

  pattern_.resize(npaths, ndof_);
  pattern_.reserve(row_nnz);
  for (int i = 0; i < npaths; ++i)
    for (int c : row_cols[i]) pattern_.insert(i, c) = 0.0;
  pattern_.makeCompressed();
}

std::vector<int> WirePaths::dofsOf(int path) const {
  std::vector<int> cols;
  for (SparseMatrixRM::InnerIterator it(pattern_, path); it; ++it) cols.push_back(it.col());
  return cols;
}

/// The current points of a pose-dependent path (WirePaths::poseDependent) into flat arrays.
struct PathGatherer {
  Vec3* P;      ///< position in G (m)
  Vec3* u;      ///< segment direction
  double* len;  ///< segment length (m)
  int* link;
  Vec3* p_L;    ///< position in the link frame (m)
  int* slot;    ///< PathPoint::slot
  int* key;     ///< 2 k for model point k; odd for tangent points after it
  /// The segment to the next point: 0 straight (computed after the wraps), 1 a geodesic over
  /// a surface (direction 0), 2 a wrap's straight part given by the wrap (direction dl/dp).
  char* surf;

  /// Conditional and moving points, then the wraps in order; returns the point count and
  /// writes the path's length (m).
  int gather(const WirePaths& W, int i, const PoseGeometry& pose, double& length_m) const {
    const WirePaths::DynamicPath& D = W.dynamic_paths_[W.dynamic_[i]];
    const auto& pts = W.points_[i];
    const auto& slots = W.slot_of_point_[i];
    const Eigen::VectorXd& q = pose.coordinate_values;
    int n = 0;
    for (int k = 0; k < static_cast<int>(pts.size()); ++k) {
      const WirePaths::PointLaw& law = D.laws[k];
      if (law.condition_coordinate >= 0) {
        const double v = q[law.condition_coordinate];
        if (!(v >= law.condition_min && v <= law.condition_max)) continue;
      }
      Vec3 p = pts[k].p_L_m;
      for (int c = 0; c < 3; ++c)
        if (law.moving_coordinate[c] >= 0) p[c] = law.function[c].value(q[law.moving_coordinate[c]]);
      P[n] = pose.pointInGround(pts[k].link, p);
      p_L[n] = p;
      link[n] = pts[k].link;
      slot[n] = slots[k];
      key[n] = 2 * k;
      surf[n] = 0;
      ++n;
    }
    for (const WirePaths::PathWrap& w : D.wraps) wrap(W.surfaces_[w.surface], w, pose, n);
    double l = 0;
    for (int a = 0; a + 1 < n; ++a) {
      if (surf[a]) {
        if (surf[a] == 1) u[a].setZero();
        l += len[a];
      } else {
        l += segmentLength(P[a + 1] - P[a], 0.0, u[a], len[a]);
      }
    }
    if (n > 0) {
      u[n - 1].setZero();
      len[n - 1] = 0;
    }
    length_m = l;
    return n;
  }

  /// Moving points' terms g . R_GB e_k f_k'(q) of row i (stored values `row`), after the
  /// per-DOF part: zeroes the columns only they touch, then adds them.
  static void addCoordinateTerms(const WirePaths& W, int i, const PoseGeometry& pose, int n,
                                 int o, WireKinematicsData& data, double* row) {
    const int t0 = W.term_offset_[i], t1 = W.term_offset_[i + 1];
    if (t0 == t1) return;
    const WirePaths::DynamicPath& D = W.dynamic_paths_[W.dynamic_[i]];
    for (int v : D.term_only_values) row[v] = 0;
    for (int t = t0; t < t1; ++t) data.coordinate_term_dl_m[t] = 0;
    const Vec3* u = data.segment_u_G.data() + o;
    for (int a = 0; a < n; ++a) {
      const int key = data.key_[o + a];
      if (key & 1) continue;
      const WirePaths::PointLaw& law = D.laws[key / 2];
      const int link = data.point_link[o + a];
      for (int c = 0; c < 3; ++c) {
        const int t = law.term[c];
        if (t < 0) continue;
        const Vec3 e = link < 0 ? Vec3(Vec3::Unit(c)) : Vec3(pose.R_GL[link].col(c));
        const double v = lengthGradientAt(u, n, a).dot(e) *
                         law.function[c].derivative(pose.coordinate_values[law.moving_coordinate[c]]);
        data.coordinate_term_dl_m[t] = v;
        row[W.term_value_[t]] += v;
      }
    }
  }

  /// One wrap: of the segments between the first and last current model points of its
  /// range, the first the straight line passes through the surface, else the forced wrap
  /// that lengthens the path least (OpenSim's choice); inserts its two points on the
  /// surface's body: the tangent points, or (WrapSegment::anchored_at_ends, the ellipsoid)
  /// the body's points at P and Q with the wrap's straight parts given as dl/dp.
  void wrap(const WirePaths::Surface& S, const WirePaths::PathWrap& w, const PoseGeometry& pose,
            int& n) const {
    int first = -1, last = -1;
    for (int a = 0; a < n; ++a)
      if (!(key[a] & 1) && key[a] >= 2 * w.begin && key[a] <= 2 * w.end) {
        if (first < 0) first = a;
        last = a;
      }
    if (first < 0 || last <= first) return;
    const Mat3 R_GS = (S.link < 0 ? Mat3::Identity() : pose.R_GL[S.link]) * S.R_LS;
    const Vec3 p_GS = pose.pointInGround(S.link, S.p_LS_m);
    WrapSegment best;
    int at = -1;
    double best_change = std::numeric_limits<double>::infinity();
    for (int a = first; a < last; ++a) {
      if (surf[a]) continue;
      const Vec3 p = R_GS.transpose() * (P[a] - p_GS), r = R_GS.transpose() * (P[a + 1] - p_GS);
      const WrapSegment ws = wrapSegment(S.shape, p, r);
      if (ws.status == WrapStatus::None) continue;
      if (ws.status == WrapStatus::Intersecting) {
        best = ws;
        at = a;
        break;
      }
      const double change = (ws.t1_S_m - p).norm() + ws.surface_length_m +
                            (r - ws.t2_S_m).norm() - (r - p).norm();
      if (change < best_change) {
        best_change = change;
        best = ws;
        at = a;
      }
    }
    if (at < 0) return;
    for (int a = n - 1; a > at; --a) {
      P[a + 2] = P[a];
      p_L[a + 2] = p_L[a];
      link[a + 2] = link[a];
      slot[a + 2] = slot[a];
      key[a + 2] = key[a];
      surf[a + 2] = surf[a];
      len[a + 2] = len[a];
      u[a + 2] = u[a];
    }
    n += 2;
    const Vec3 p_S = R_GS.transpose() * (P[at] - p_GS), q_S = R_GS.transpose() * (P[at + 3] - p_GS);
    for (int j = 0; j < 2; ++j) {
      const Vec3& t = best.anchored_at_ends ? (j == 0 ? p_S : q_S)
                                            : (j == 0 ? best.t1_S_m : best.t2_S_m);
      const int a = at + 1 + j;
      p_L[a] = S.R_LS * t + S.p_LS_m;
      P[a] = R_GS * t + p_GS;
      link[a] = S.link;
      slot[a] = w.slot;
      key[a] = key[at] | 1;
      surf[a] = j == 0 ? 1 : 0;
    }
    len[at + 1] = best.surface_length_m;
    if (best.anchored_at_ends) {
      surf[at] = surf[at + 2] = 2;
      u[at] = -(R_GS * best.dl_dp_S);
      len[at] = (best.t1_S_m - p_S).norm();
      u[at + 2] = R_GS * best.dl_dq_S;
      len[at + 2] = (q_S - best.t2_S_m).norm();
    }
  }
};

WireKinematicsData::WireKinematicsData(const WirePaths& paths)
    : length_m(Eigen::VectorXd::Zero(paths.size())),
      J(paths.jacobianPattern()),
      lengthening_speed_m_per_s(Eigen::VectorXd::Zero(paths.size())) {
  const size_t np = static_cast<size_t>(paths.pointOffset(paths.size()));
  point_G_m.assign(np, Vec3::Zero());
  segment_u_G.assign(np, Vec3::Zero());
  segment_length_m.assign(np, 0.0);
  point_count.assign(paths.size(), 0);
  point_link.assign(np, -1);
  point_L_m.assign(np, Vec3::Zero());
  for (int i = 0; i < paths.size(); ++i) {
    const auto& pts = paths.points(i);
    point_count[i] = static_cast<int>(pts.size());
    for (size_t k = 0; k < pts.size(); ++k) {
      point_link[paths.pointOffset(i) + k] = pts[k].link;
      point_L_m[paths.pointOffset(i) + k] = pts[k].p_L_m;
    }
  }
  coordinate_term_dl_m.assign(paths.coordinateTermOffset(paths.size()), 0.0);
  force_.resize(paths.max_links_ + 1);
  moment_.resize(paths.max_links_ + 1);
  slot_.assign(np, -1);
  key_.assign(np, 0);
  surf_.assign(np, 0);
}

double computePathSegments(const Vec3* p_G_m, int n, double contact_radius_m, Vec3* u_G,
                           double* distance_m) {
  double l = 0;
  for (int k = 0; k + 1 < n; ++k)
    l += segmentLength(p_G_m[k + 1] - p_G_m[k], contact_radius_m, u_G[k], distance_m[k]);
  if (n > 0) {
    u_G[n - 1].setZero();
    distance_m[n - 1] = 0;
  }
  return l;
}

double pathLengtheningSpeed(const Vec3* u_G, const Vec3* v_G, int n) {
  double ldot = 0;
  for (int k = 0; k + 1 < n; ++k) ldot += u_G[k].dot(v_G[k + 1] - v_G[k]);
  return ldot;
}

void computeWireLengths(const WirePaths& paths, const PoseGeometry& pose,
                        Eigen::Ref<Eigen::VectorXd> lengths_m) {
  for (int i = 0; i < paths.size(); ++i) {
    if (paths.dynamic_[i] >= 0) {
      thread_local std::vector<Vec3> P, u, p_L;
      thread_local std::vector<double> len;
      thread_local std::vector<int> link, slot, key;
      thread_local std::vector<char> surf;
      const size_t m = static_cast<size_t>(paths.pointOffset(i + 1) - paths.pointOffset(i));
      if (P.size() < m) {
        for (auto* v : {&P, &u, &p_L}) v->resize(m);
        len.resize(m);
        for (auto* v : {&link, &slot, &key}) v->resize(m);
        surf.resize(m);
      }
      const PathGatherer g{P.data(),    u.data(),    len.data(), link.data(),
                           p_L.data(),  slot.data(), key.data(), surf.data()};
      g.gather(paths, i, pose, lengths_m[i]);
      continue;
    }
    const auto& pts = paths.points_[i];
    double l = 0, distance;
    Vec3 u;
    Vec3 prev = pose.pointInGround(pts[0].link, pts[0].p_L_m);
    for (size_t k = 1; k < pts.size(); ++k) {
      const Vec3 p = pose.pointInGround(pts[k].link, pts[k].p_L_m);
      l += segmentLength(p - prev, 0.0, u, distance);
      prev = p;
    }
    lengths_m[i] = l;
  }
}

void computeWireKinematics(const WirePaths& paths, const PoseGeometry& pose,
                           WireKinematicsData& data) {
  double* values = data.J.valuePtr();
  const int* row_start = data.J.outerIndexPtr();
  for (int i = 0; i < paths.size(); ++i) {
    const auto& pts = paths.points_[i];
    int n = static_cast<int>(pts.size());
    const int o = paths.point_offset_[i];
    Vec3* P = data.point_G_m.data() + o;
    const Vec3* dir = data.segment_u_G.data() + o;
    const int* slot = paths.slot_of_point_[i].data();
    const bool dynamic = paths.dynamic_[i] >= 0;
    double* row = values + row_start[i];
    if (!dynamic) {
      for (int k = 0; k < n; ++k) P[k] = pose.pointInGround(pts[k].link, pts[k].p_L_m);
      data.length_m[i] = computePathSegments(P, n, 0.0, data.segment_u_G.data() + o,
                                             data.segment_length_m.data() + o);
    } else {
      const PathGatherer g{P,
                           data.segment_u_G.data() + o,
                           data.segment_length_m.data() + o,
                           data.point_link.data() + o,
                           data.point_L_m.data() + o,
                           data.slot_.data() + o,
                           data.key_.data() + o,
                           data.surf_.data() + o};
      n = data.point_count[i] = g.gather(paths, i, pose, data.length_m[i]);
      slot = g.slot;
    }

    const auto& links = paths.links_[i];
    const int nl = static_cast<int>(links.size());
    if (dynamic && nl == 0) PathGatherer::addCoordinateTerms(paths, i, pose, n, o, data, row);
    if (nl == 0) continue;
    for (int s = 0; s < nl; ++s) {
      data.force_[s].setZero();
      data.moment_[s].setZero();
    }
    // Spatial force of point k: g_k = u_{k-1} - u_k at P[k]; moment about Ground's origin.
    for (int k = 0; k < n; ++k) {
      const int s = slot[k];
      if (s < 0) continue;
      const Vec3 g = lengthGradientAt(dir, n, k);
      data.force_[s] += g;
      data.moment_[s] += P[k].cross(g);
    }
    for (int s = 0; s < nl; ++s) {  // deepest first: children before parents
      const auto& pl = links[s];
      const Vec3& F = data.force_[s];
      const Vec3& M = data.moment_[s];
      // Moment about the joint origin, shared by the mobilizer's rotational DOFs; a DOF's
      // entry is its twist (w_d, v_d) paired with the spatial force (M_o, F): w_d.M_o + v_d.F.
      const Vec3 M_o = M - pose.joint_origin_G_m[pl.link].cross(F);
      for (int q = 0; q < pl.dof_count; ++q) {
        const int d = pl.dof_offset + q;
        const char kind = paths.dof_kind_[d];
        row[pl.value_offset + q] =
            kind == 2 ? pose.dof_axis_G[d].dot(M_o) + pose.dof_linear_G[d].dot(F)
                      : pose.dof_axis_G[d].dot(kind ? M_o : F);
      }
      if (pl.parent_slot >= 0) {
        data.force_[pl.parent_slot] += F;
        data.moment_[pl.parent_slot] += M;
      }
    }
    if (dynamic) PathGatherer::addCoordinateTerms(paths, i, pose, n, o, data, row);
  }
}

void computeLengtheningSpeeds(const Eigen::Ref<const Eigen::VectorXd>& u,
                              WireKinematicsData& data) {
  data.lengthening_speed_m_per_s.noalias() = data.J * u;
}

}  // namespace somato
