// somato/plugin/virtual_links/link_set.h -- the massless virtual links of a model and the path
// points that touch them: the bookkeeping shared by the position balance (VirtualLinkBalance,
// virtual_links.h: inverse dynamics, statics, moment arms) and the rate balance
// (VirtualLinkRateBalance, link_rates.h: quasi-static links of forward dynamics).
//
// Two representations of the link poses (LinkPoseSource):
//   State     the system's own virtual links, bodies on Free mobilizers: poses in the state's q.
//   External  the paths model's virtual links that are not bodies of the system (quasi-static
//             links): the poses come from elsewhere (the force element's z variables).
// Either way the solvers work on VirtualLinkFrames, the ground frames of the links and of their
// parents, and on BodyMotion, every body's ground pose and velocity.
//
// Per path point j (points of path i: [pathBegin(i), pathEnd(i))), in G:
//   position  p_j = o_G + R_G p_L on a link, X_GB p_L on a body, p_L on ground (m)
//   arm       a_j from the origin of its link (p_j - o_G) or body (R_GB p_L) (m)
//   velocity  v_B + w_B x (p_j - o_B), B its body or a link point's parent: the links held
//             fixed on their parents (m/s)
// and per path i and link v it touches, the J_x row (the core segment rule,
// somato/core/paths/wire_kinematics.h, e_j = lengthGradientAt):
//   dl_i/d(dtheta_v, dp_v) = (sum_j a_j x e_j, sum_j e_j)  over the points j of path i on v,
// for the left increments R_G <- exp(dtheta) R_G, o_G <- o_G + dp (in G).
// Groups: links coupled by a shared path (union-find over the paths; groups numbered by their
// first link, links in index order, paths in model order).
#pragma once

#include <somato/core/paths/wire_kinematics.h>
#include <somato/plugin/system/system.h>

#include <string>
#include <vector>

namespace somato {

enum class LinkPoseSource {
  State,     ///< the system's virtual links (bodies on Free mobilizers; poses in q)
  External,  ///< the paths model's virtual links absent from the system (poses given)
};

/// Ground frames of the links and of their parents (workspace, one entry per link).
struct VirtualLinkFrames {
  std::vector<Mat3> R_GP, R_G;  ///< parent's and link's orientation in G
  std::vector<Vec3> p_GP, o_G;  ///< parent's and link's origin in G (m)
  void resize(int links);
};

/// Ground pose and spatial velocity of every Simbody body, indexed by MobilizedBodyIndex
/// (workspace).
struct BodyMotion {
  std::vector<SimTK::Transform> X_GB;
  std::vector<SimTK::SpatialVec> V_GB;  ///< (angular, linear of the origin), rad/s and m/s
};

/// The virtual links of a model and their paths. Immutable once built: one object may serve
/// any number of threads, each with its own frames and body motion.
class VirtualLinkSet {
 public:
  struct Link {
    std::string name;
    SimTK::MobilizedBodyIndex body;    ///< its own body (State source); invalid (External)
    SimTK::MobilizedBodyIndex parent;  ///< the parent body; invalid = ground
    FramePose default_pose;            ///< X_FM at the model's default (F = parent body frame)
    bool rotates = false;              ///< some of its points off its origin
  };
  struct Point {
    int link = -1;  ///< the link it is fixed on, -1 for a body or ground point
    SimTK::MobilizedBodyIndex
        body;                 ///< a body point's body, a link point's parent; invalid = ground
    Vec3 p_L = Vec3::Zero();  ///< in the frame of its link or body (m)
  };
  struct Group {
    std::vector<int> links;  ///< link indices, increasing
    std::vector<int> paths;  ///< the paths that touch them, increasing
  };

  /// All paths of paths_model (wires, then cartilages). State: paths_model must be
  /// system.model(), and its virtual links are the system's Free-mobilized bodies. External: the
  /// links are paths_model's virtual links that the system lacks; every other body of the paths
  /// must be in the system. Throws std::invalid_argument for a body missing from the system or
  /// (External) a link whose parent is a link.
  VirtualLinkSet(const SomatoSystem& system, const Model& paths_model, LinkPoseSource source);

  LinkPoseSource source() const { return source_; }
  int linkCount() const { return static_cast<int>(links_.size()); }
  int pathCount() const { return static_cast<int>(path_begin_.size()) - 1; }
  int pointCount() const { return static_cast<int>(points_.size()); }
  int bodyCount() const { return body_count_; }
  const Link& link(int v) const { return links_[v]; }
  /// Topology link of link v (in the system's topology for State, the paths model's for External).
  int topologyLink(int v) const { return topology_link_[v]; }
  const Point& point(int j) const { return points_[j]; }
  int pathBegin(int path) const { return path_begin_[path]; }
  int pathEnd(int path) const { return path_begin_[path + 1]; }
  /// The links path `path` touches, in the order of its points: slots
  /// [touchBegin(path), touchEnd(path)) of touchedLink().
  int touchBegin(int path) const { return touch_begin_[path]; }
  int touchEnd(int path) const { return touch_begin_[path + 1]; }
  int touchedLink(int slot) const { return touched_[slot]; }
  int touchCount() const { return static_cast<int>(touched_.size()); }
  const std::vector<Group>& groups() const { return groups_; }
  int groupOf(int v) const { return group_of_[v]; }
  /// Index of link v in its group's list.
  int slotInGroup(int v) const { return slot_in_group_[v]; }

  /// Every body's pose (and velocity) from a state realized to Stage::Position
  /// (Stage::Velocity); `motion` is resized on first use.
  void readBodies(const SimTK::State& state, bool velocities, BodyMotion& motion) const;
  /// The parents' frames (R_GP, p_GP) from the bodies' poses and, for the State source, the
  /// links' frames (R_G, o_G) too.
  void readFrames(const BodyMotion& motion, VirtualLinkFrames& frames) const;
  /// Position p (m, in G) and arm a (m, from its link's or body's origin, in G) of point j
  /// (see the top of this file).
  void pointPosition(int j, const BodyMotion& motion, const VirtualLinkFrames& frames, Vec3& p,
                     Vec3& a) const;
  /// Velocity (m/s, in G) of point j at position p, the links held fixed on their parents
  /// (readBodies with velocities).
  Vec3 pointVelocity(int j, const Vec3& p, const BodyMotion& motion) const;
  /// J_x row of path `path` on its touched link `slot` (see the top of this file): dl/dtheta
  /// (m/rad) and dl/dp (m/m) in G, from the unit segment directions u (computePathSegments) and
  /// the arms a of the path's points (arrays indexed by point, from pathBegin(path)).
  void linkGradient(int path, int slot, const Vec3* u, const Vec3* a, Vec3& dl_dtheta,
                    Vec3& dl_dp) const;

 private:
  LinkPoseSource source_;
  const SimTK::SimbodyMatterSubsystem* matter_ = nullptr;
  int body_count_ = 0;
  std::vector<Link> links_;
  std::vector<int> topology_link_;
  std::vector<Point> points_;
  std::vector<int> path_begin_, touch_begin_, touched_;
  std::vector<Group> groups_;
  std::vector<int> group_of_, slot_in_group_;
};

}  // namespace somato
