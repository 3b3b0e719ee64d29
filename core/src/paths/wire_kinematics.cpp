#include <somato/core/paths/wire_kinematics.h>

#include <Eigen/Geometry>
#include <algorithm>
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
  for (size_t d = 0; d < nd; ++d) {
    const Link& L = topology.links[topology.dof_link[d]];
    dof_prismatic[d] = (L.type == JointType::Free && int(d) - L.dof_offset >= 3) ? 1 : 0;
    dof_screw[d] = L.type == JointType::Custom ? 1 : 0;
  }
}

WirePaths::WirePaths(const Model& model, const Topology& topology) : ndof_(topology.ndof) {
  auto resolve = [&](const std::string& owner, const AttachmentPoint& a) {
    const int link = topology.findLink(a.body);
    if (link == -2)
      throw std::invalid_argument("path '" + owner + "': unknown body '" + a.body + "'");
    return Point{link, a.position_m};
  };
  for (const Wire& w : model.wires) {
    names_.push_back(w.name);
    std::vector<Point> pts;
    for (const AttachmentPoint& a : w.points) pts.push_back(resolve(w.name, a));
    points_.push_back(std::move(pts));
  }
  for (const Cartilage& c : model.cartilages) {
    names_.push_back(c.name);
    points_.push_back({resolve(c.name, c.a), resolve(c.name, c.b)});
  }
  point_offset_.assign(1, 0);
  for (const auto& pts : points_) point_offset_.push_back(point_offset_.back() + int(pts.size()));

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
  std::vector<int> row_nnz(npaths, 0);
  std::vector<std::vector<int>> row_cols(npaths);
  for (int i = 0; i < npaths; ++i) {
    const auto& pts = points_[i];
    int lca = pts.empty() ? -1 : pts[0].link;
    for (const Point& p : pts) lca = topology.commonAncestor(lca, p.link);
    // Links strictly below the common ancestor on the way to each point's link.
    std::vector<int> set;
    for (const Point& p : pts)
      for (int k = p.link; k != lca && k >= 0; k = topology.links[k].parent)
        if (std::find(set.begin(), set.end(), k) == set.end()) set.push_back(k);
    std::sort(set.begin(), set.end());  // ascending: parents first, columns ascending
    std::unordered_map<int, int> value_offset;
    int nv = 0;
    for (int k : set) {
      value_offset[k] = nv;
      for (int d = 0; d < topology.links[k].dof_count; ++d)
        row_cols[i].push_back(topology.links[k].dof_offset + d);
      nv += topology.links[k].dof_count;
    }
    row_nnz[i] = nv;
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

WireKinematicsData::WireKinematicsData(const WirePaths& paths)
    : length_m(Eigen::VectorXd::Zero(paths.size())),
      J(paths.jacobianPattern()),
      lengthening_speed_m_per_s(Eigen::VectorXd::Zero(paths.size())) {
  const size_t np = static_cast<size_t>(paths.pointOffset(paths.size()));
  point_G_m.assign(np, Vec3::Zero());
  segment_u_G.assign(np, Vec3::Zero());
  segment_length_m.assign(np, 0.0);
  force_.resize(paths.max_links_ + 1);
  moment_.resize(paths.max_links_ + 1);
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
    const int n = static_cast<int>(pts.size());
    const int o = paths.point_offset_[i];
    Vec3* P = data.point_G_m.data() + o;
    const Vec3* dir = data.segment_u_G.data() + o;
    for (int k = 0; k < n; ++k) P[k] = pose.pointInGround(pts[k].link, pts[k].p_L_m);
    data.length_m[i] = computePathSegments(P, n, 0.0, data.segment_u_G.data() + o,
                                           data.segment_length_m.data() + o);

    const auto& links = paths.links_[i];
    const int nl = static_cast<int>(links.size());
    if (nl == 0) continue;
    for (int s = 0; s < nl; ++s) {
      data.force_[s].setZero();
      data.moment_[s].setZero();
    }
    // Spatial force of point k: g_k = u_{k-1} - u_k at P[k]; moment about Ground's origin.
    const auto& slot = paths.point_slot_[i];
    for (int k = 0; k < n; ++k) {
      const int s = slot[k].slot;
      if (s < 0) continue;
      const Vec3 g = lengthGradientAt(dir, n, k);
      data.force_[s] += g;
      data.moment_[s] += P[k].cross(g);
    }
    double* row = values + row_start[i];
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
  }
}

void computeLengtheningSpeeds(const Eigen::Ref<const Eigen::VectorXd>& u,
                              WireKinematicsData& data) {
  data.lengthening_speed_m_per_s.noalias() = data.J * u;
}

}  // namespace somato
