// somato/plugin/virtual_links/link_rates.h -- velocities of quasi-static (massless) virtual links
// from the rate-level balance of forward dynamics (docs/method.md section 4):
//     J_x^T T = 0,   T_i = a_i + spring_i(l_i) + c_i (ldot0_i + J_x,i xdot)   (taut paths)
// J_x (VirtualLinkSet::linkGradient, in F = the parent's body frame) the paths' length rates per
// link velocity xdot = (w, v of M in F, expressed in F), ldot0 the lengthening speeds with the
// links held to their parents, a the active tensions, spring and c the core path law's spring
// tension and damping in effect (somato/core/paths/path_law.h: pathLawAt). Per group of links a
// linear system, with an active set for the tension-only clamp (a wire whose trial tension is
// not positive leaves the system; cartilages always stay), regularised by a small drag
// eps diag(0.05^2 m^2 per rotation DOF, 1 per translation DOF):
//   eps = drag_fraction max(c_max, 1e-3 N s/m) of the group's paths, raised (drag_limits_rates)
//   to G / r, G = sum T (1/a + 1/b) the lateral stiffness of its link points (a, b the adjacent
//   segment lengths, at least kSegmentContactRadius_m), r the largest k/c of its paths.
// The drag's power eps xdot^2 is returned as dissipation. No pretension, tone or anchor (the
// position balance's rule for unknown tensions, virtual_links.h): the tensions are the force
// element's, and a link whose paths are all slack keeps its pose (velocity 0).
#pragma once

#include <somato/core/paths/path_law.h>
#include <somato/plugin/virtual_links/link_set.h>

#include <vector>

namespace somato {

struct LinkRateOptions {
  /// Regularising drag as a fraction of the group's largest damping coefficient.
  double drag_fraction = 1e-4;
  /// Raise the drag so that no link mode is faster than its paths' k/c.
  bool drag_limits_rates = true;
};

class VirtualLinkRateBalance;

/// Scratch and results of VirtualLinkRateBalance::solve (one per State or thread).
class VirtualLinkRateWorkspace {
 public:
  explicit VirtualLinkRateWorkspace(const VirtualLinkRateBalance& balance);
  /// Per link: velocity (w, v of M in F, in F; rad/s, m/s) of the last solve.
  std::vector<SimTK::SpatialVec> V_FM;
  /// Per path: lengthening speed (m/s) with the links moving at V_FM.
  Eigen::VectorXd ldot;
  /// Power (W) of the regularising drag in the last solve.
  double dissipation_W = 0;

 private:
  friend class VirtualLinkRateBalance;
  struct Group {                                   // n = 6 x links DOFs, m paths
    std::vector<double> A;                         ///< n x n, column-major (lower triangle used)
    std::vector<double> R;                         ///< m x n, row-major: the paths' rows of J_x
    std::vector<double> rhs, xd, spring, damping;  ///< n, n, m, m
    std::vector<char> taut;                        ///< m
  };
  std::vector<SimTK::SpatialVec> jx_;  ///< per touch slot: J_x row (in F)
  std::vector<Group> groups_;
  std::vector<char> active_;  ///< per path: in the active set
};

/// The rate balance of a VirtualLinkSet (External poses) with the paths' force laws. Immutable.
class VirtualLinkRateBalance {
 public:
  /// laws: per path of the set (wires, then cartilages), as the force element applies them.
  VirtualLinkRateBalance(const VirtualLinkSet& set, std::vector<PathLaw> laws,
                         LinkRateOptions options = {});
  const VirtualLinkSet& linkSet() const { return set_; }

  /// Solves the link velocities into ws.V_FM and the paths' speeds into ws.ldot. Inputs, in G:
  /// the frames' R_GP (F of each link), per point the arm a and the unit segment direction u
  /// (computePathSegments, contact radius 0) and segment length |d| (m); per path the length l
  /// (m), the speed ldot0 (m/s) with the links held to their parents and the active tension a
  /// (N).
  void solve(const VirtualLinkFrames& frames, const std::vector<Vec3>& arm,
             const std::vector<Vec3>& dir, const std::vector<double>& seg,
             const Eigen::VectorXd& length_m, const Eigen::VectorXd& ldot0_m_per_s,
             const double* active_N, VirtualLinkRateWorkspace& ws) const;

 private:
  friend class VirtualLinkRateWorkspace;
  const VirtualLinkSet& set_;
  std::vector<PathLaw> laws_;
  LinkRateOptions options_;
};

}  // namespace somato
