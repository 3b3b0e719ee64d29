// The virtual links of a model and the path points that touch them (see link_set.h).
#include <somato/plugin/system/convert.h>
#include <somato/plugin/virtual_links/link_set.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <numeric>
#include <stdexcept>

namespace somato {

void VirtualLinkFrames::resize(int links) {
  R_GP.assign(links, Mat3::Identity());
  R_G.assign(links, Mat3::Identity());
  p_GP.assign(links, Vec3::Zero());
  o_G.assign(links, Vec3::Zero());
}

VirtualLinkSet::VirtualLinkSet(const SomatoSystem& system, const Model& paths_model,
                               LinkPoseSource source)
    : source_(source) {
  const bool in_state = source == LinkPoseSource::State;
  const Topology& st = system.topology();
  const Topology ptopo = in_state ? st : buildTopology(paths_model);
  const WirePaths paths(in_state ? system.model() : paths_model, ptopo);
  matter_ = &system.matter();
  body_count_ = matter_->getNumBodies();
  auto bodyOf = [&](int plink) -> SimTK::MobilizedBodyIndex {
    if (plink < 0) return SimTK::MobilizedBodyIndex();
    const int sl = in_state ? plink : st.findLink(ptopo.links[plink].name);
    if (sl < 0) return SimTK::MobilizedBodyIndex();
    const SimTK::MobilizedBodyIndex b = system.mobilizedBody(sl).getMobilizedBodyIndex();
    return b == SimTK::GroundIndex ? SimTK::MobilizedBodyIndex() : b;
  };
  std::vector<int> link_of(ptopo.links.size(), -1);
  for (size_t k = 0; k < ptopo.links.size(); ++k) {
    const somato::Link& L = ptopo.links[k];
    if (in_state) {
      if (!L.is_virtual) continue;
    } else {
      if (st.findLink(L.name) >= 0) continue;
      if (!L.is_virtual)
        throw std::invalid_argument("virtual links: body '" + L.name +
                                    "' of the paths model is not in the Simbody system");
      if (L.parent >= 0 && st.findLink(ptopo.links[L.parent].name) < 0)
        throw std::invalid_argument(
            "virtual links: virtual link '" + L.name +
            "' has a virtual link as parent (not supported quasi-statically)");
    }
    link_of[k] = linkCount();
    Link v;
    v.name = L.name;
    if (in_state) {
      v.body = bodyOf(static_cast<int>(k));
      const SimTK::MobilizedBodyIndex p = system.mobilizedBody(static_cast<int>(k))
                                              .getParentMobilizedBody()
                                              .getMobilizedBodyIndex();
      if (p != SimTK::GroundIndex) v.parent = p;
    } else {
      v.parent = bodyOf(L.parent);
    }
    v.default_pose = paths_model.virtual_links[L.element].default_pose;
    links_.push_back(v);
    topology_link_.push_back(static_cast<int>(k));
  }
  // Points, the links each path touches and the groups (union-find over shared paths).
  const int nv = linkCount();
  std::vector<int> uf(nv);
  std::iota(uf.begin(), uf.end(), 0);
  auto find = [&](int v) {
    while (uf[v] != v) v = uf[v] = uf[uf[v]];
    return v;
  };
  path_begin_.push_back(0);
  touch_begin_.push_back(0);
  for (int i = 0; i < paths.size(); ++i) {
    const int first = static_cast<int>(touched_.size());
    for (const WirePaths::Point& q : paths.points(i)) {
      Point pt;
      pt.p_L = q.p_L_m;
      pt.link = q.link >= 0 ? link_of[q.link] : -1;
      if (pt.link >= 0) {
        pt.body = links_[pt.link].parent;
        if (pt.p_L.norm() > 1e-12) links_[pt.link].rotates = true;
        if (std::find(touched_.begin() + first, touched_.end(), pt.link) == touched_.end())
          touched_.push_back(pt.link);
      } else {
        pt.body = bodyOf(q.link);
      }
      points_.push_back(pt);
    }
    if (paths.poseDependent(i) && static_cast<int>(touched_.size()) > first)
      throw std::invalid_argument("wire '" + paths.names()[i] +
                                  "': conditional or moving points and wrapping surfaces are "
                                  "not supported with virtual links (it touches one)");
    for (size_t t = first + 1; t < touched_.size(); ++t)
      uf[find(touched_[t])] = find(touched_[first]);
    path_begin_.push_back(static_cast<int>(points_.size()));
    touch_begin_.push_back(static_cast<int>(touched_.size()));
  }
  std::vector<int> group_of_root(nv, -1);
  group_of_.assign(nv, -1);
  slot_in_group_.assign(nv, -1);
  for (int v = 0; v < nv; ++v) {
    const int r = find(v);
    if (group_of_root[r] < 0) {
      group_of_root[r] = static_cast<int>(groups_.size());
      groups_.emplace_back();
    }
    Group& g = groups_[group_of_root[r]];
    group_of_[v] = group_of_root[r];
    slot_in_group_[v] = static_cast<int>(g.links.size());
    g.links.push_back(v);
  }
  for (int i = 0; i < pathCount(); ++i)
    if (touchEnd(i) > touchBegin(i)) groups_[group_of_[touched_[touchBegin(i)]]].paths.push_back(i);
}

void VirtualLinkSet::readBodies(const SimTK::State& state, bool velocities,
                                BodyMotion& motion) const {
  // Every body's pose and velocity once (each Simbody accessor is a checked cache lookup).
  motion.X_GB.resize(body_count_);
  motion.V_GB.resize(body_count_);
  for (SimTK::MobilizedBodyIndex b(0); b < body_count_; ++b) {
    const SimTK::MobilizedBody& mb = matter_->getMobilizedBody(b);
    motion.X_GB[b] = mb.getBodyTransform(state);
    if (velocities) motion.V_GB[b] = mb.getBodyVelocity(state);
  }
}

void VirtualLinkSet::readFrames(const BodyMotion& motion, VirtualLinkFrames& frames) const {
  for (int v = 0; v < linkCount(); ++v) {
    const Link& L = links_[v];
    // F is the parent's body frame and M the link's frame.
    const SimTK::Transform& X_GP = motion.X_GB[L.parent.isValid() ? L.parent : SimTK::GroundIndex];
    frames.R_GP[v] = toEigen(X_GP.R());
    frames.p_GP[v] = toEigen(X_GP.p());
    if (!L.body.isValid()) continue;
    const SimTK::Transform& X_GM = motion.X_GB[L.body];
    frames.R_G[v] = toEigen(X_GM.R());
    frames.o_G[v] = toEigen(X_GM.p());
  }
}

void VirtualLinkSet::pointPosition(int j, const BodyMotion& motion, const VirtualLinkFrames& frames,
                                   Vec3& p, Vec3& a) const {
  const Point& pt = points_[j];
  if (pt.link >= 0) {
    p = frames.o_G[pt.link] + frames.R_G[pt.link] * pt.p_L;
    a = p - frames.o_G[pt.link];
  } else if (pt.body.isValid()) {
    const SimTK::Transform& X = motion.X_GB[pt.body];
    a = toEigen(X.R() * toSimTK(pt.p_L));
    p = toEigen(X.p()) + a;
  } else {
    a.setZero();
    p = pt.p_L;
  }
}

Vec3 VirtualLinkSet::pointVelocity(int j, const Vec3& p, const BodyMotion& motion) const {
  const Point& pt = points_[j];
  if (!pt.body.isValid()) return Vec3::Zero();
  // v_B + w_B x (p - o_B); a link point moves with the link's parent.
  const SimTK::SpatialVec& V = motion.V_GB[pt.body];
  return toEigen(V[1]) + toEigen(V[0]).cross(p - toEigen(motion.X_GB[pt.body].p()));
}

void VirtualLinkSet::linkGradient(int path, int slot, const Vec3* u, const Vec3* a, Vec3& dl_dtheta,
                                  Vec3& dl_dp) const {
  const int v = touched_[slot], b = pathBegin(path), n = pathEnd(path) - b;
  dl_dtheta.setZero();
  dl_dp.setZero();
  for (int k = 0; k < n; ++k) {
    if (points_[b + k].link != v) continue;
    const Vec3 e = lengthGradientAt(u, n, k);
    dl_dtheta += a[k].cross(e);
    dl_dp += e;
  }
}

}  // namespace somato
