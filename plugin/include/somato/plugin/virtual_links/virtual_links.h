// somato/plugin/virtual_links/virtual_links.h -- poses and speeds of the virtual links, which
// motion capture does not observe (docs/method.md sections 1 and 5).
//
// Rule (docs/inverse-dynamics.md, "Virtual-link poses and speeds"): with the skeleton held,
// the massless virtual links sit at a minimum of the potential energy of the paths that
// touch them and of the links' anchors,
//     V = sum_i phi_i(l_i) + sum_v 1/2 k_a |p_FM,v - p_FM0,v|^2,
//   wires (muscle, tendon, ligament; pull only):  phi_i = k_i psi(l_i - l0_i) + T_nom,i l_i,
//   cartilage (pushes and pulls):                 phi_i = 1/2 k_i (l_i - l0_i)^2 + T_nom,i l_i,
// whose path tension is T_i = dphi_i/dl_i: for a wire T_i = k_i max(0, l_i - l0_i) + T_nom,i
// (psi blends the kink over |l - l0| < delta/2 with a quadratic, so T is C1; delta =
// slack_blend_m: the core path law's smoothedSpringTension of width delta/2, without damping
// or toe region, somato/core/paths/path_law.h), for cartilage T_i = k_i (l_i - l0_i) + T_nom,i.
// k_i: the path's stiffness (the wire's, else the model's per-kind default, else 1 N/m), l0_i its
// slack / rest length (else its length at the default pose), T_nom,i a constant nominal tension:
// the pretension (default 1 N for wires, 0 for cartilage) plus the passive tone (muscles
// tone_fraction F_max, default 2 %; a tendon the tones of the muscles it meets at a link).
// The anchor (anchor_stiffness_N_per_m k_a, default 2000 N/m) holds each link's origin near its
// authored place p_FM0 in its parent's frame: it stands for the bone the wires wrap over
// there (the iliopsoas over the iliopubic eminence), which pushes where the wires' tensions
// would pull the link off its place. Where every wire at a link is slack the anchor alone
// fixes its position; a taut tendon or ligament (1e5-2e5 N/m) still drags it along.
// At a minimum the paths' forces and the anchor's on every link balance: zero net force and
// moment. For a link whose points all sit at its origin (27 of human53's 28) V is a strictly
// convex function of the link positions when no cartilage touches it (k_a > 0), so the
// balanced pose is unique and varies continuously with the skeleton.
//
// Coordinates: each virtual link's implicit Free mobilizer (F = parent body frame, M = link
// frame). Perturbations and speeds are the mobilizer's: (dtheta, dp) = rotation vector of the
// left increment R_FM <- exp(dtheta) R_FM and position increment, both in F. The balance
// residual g (6 per link, N m then N) is the gradient of V in those coordinates (the
// generalized force of the paths on the link's DOFs, with the sign of dV):
//     g = (R_GP^T sum_Q a_Q x c_Q ; R_GP^T sum_Q c_Q),  c_Q = dV/dp_Q = -(force on point Q),
// a_Q = p_Q - origin of the link (ground). g = 0 is the balance.
// A link whose points all sit at its origin has no rotational stiffness: its rotation rows of
// g are zero, it keeps its orientation relative to its parent and its angular speed is 0.
//
// Poses: per group of links that share a path, Newton's method on V with the Hessian's
// eigenvalues floored at 1e-10 of the largest (absolute values: a saddle is left downhill);
// groups of more than kEigenMax unknowns use a shifted Cholesky of H + tau I instead,
// steps limited to 0.05 m and 0.5 rad per link, backtracking (Armijo) line search on V.
// Warm-started from the state's link poses (the previous frame); a group that does not
// converge is restarted once from its links' default poses relative to their parents.
// Converged when max |g| <= tolerance_N + 1e-10 sum |T_i| and, where V may be non-convex
// (cartilage, rotating links), the Hessian has no negative eigenvalue (a saddle is left
// along its most negative direction).
// Speeds: the time derivative of the balance, H u_VL = -(dg/dt at u_VL = 0) (H the Hessian of
// V, the Jacobian of g at the balance), solved by pseudo-inverse given the skeletal speeds, so
// that the lengthening speeds J u of the paths are those of the balanced motion.
// Links, points, groups, point positions and J_x rows: VirtualLinkSet (link_set.h), shared with
// the rate balance of forward dynamics. The balance object is immutable; its scratch lives in a
// VirtualLinkWorkspace the caller owns (one per thread), sized when it is made: no memory is
// allocated per frame (only a failure's message allocates).
#pragma once

#include <somato/core/model/status.h>
#include <somato/core/paths/path_law.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/virtual_links/link_set.h>

#include <Eigen/Cholesky>

#include <string>
#include <vector>

namespace somato {

struct VirtualLinkOptions {
  int max_iterations = 300;  ///< Newton iterations per group and start (a cold start of
                             ///< a 168-unknown group needs ~210)
  /// Convergence: max |g| <= tolerance_N + 1e-10 * (sum of |T_i| at the link), N and N m.
  double tolerance_N = 1e-9;
  /// N_l constant nominal tensions T_nom (N), wires then cartilages; empty = pretension_N for
  /// every wire and 0 for every cartilage.
  Eigen::VectorXd nominal_tension_N;
  /// Pretension of wires (N) when nominal_tension_N is empty; > 0 keeps links determined.
  double pretension_N = 1.0;
  /// Width (m) of the quadratic blend of a wire's tension law about its slack length.
  double slack_blend_m = 1e-4;
  /// Passive tone (dimensionless): every muscle wire's T_nom gets tone_fraction F_max (N); a
  /// tendon that meets muscles at a link gets the sum of their tones (the tension the junction
  /// passes on), another tendon coupled to a muscle (`muscle=`) that muscle's; ignored when
  /// nominal_tension_N is given. 2 % of F_max (resting tone): enough for a junction to
  /// follow its tendon against the anchor (biceps over the whole elbow range).
  double tone_fraction = 0.02;
  /// Anchor of each link's origin to its authored place in its parent's frame (the wrap over
  /// bone that the authored place stands for): V += 1/2 k_a |p_FM - p_FM0|^2, k_a in N/m;
  /// 0 = no anchor. 2000 N/m, the stiffness of a default muscle wire: the wires' tones move a
  /// link at most ~1.4 cm off its authored place at neutral (human53), while a taut tendon or
  /// ligament (1e5-2e5 N/m) still drags its link along.
  double anchor_stiffness_N_per_m = 2000.0;
};

/// Outcome of one frame's solve.
struct VirtualLinkReport {
  /// Ok; NotConverged (the message names the link group, why, and the largest residual and
  /// where) or NumericalFailure (non-finite speeds, naming the link).
  Status status;
  int iterations = 0;       ///< largest Newton iteration count over the link groups
  int restarts = 0;         ///< groups restarted from their default poses
  double max_residual = 0;  ///< max |g| at the end (N, N m); speeds: max |H u + dg/dt|
  bool ok() const { return status.ok(); }
};

class VirtualLinkBalance;

/// The scratch of VirtualLinkBalance's solves (one per thread or per run; the warm start is
/// the state's link poses). Sized for one balance object when it is made.
class VirtualLinkWorkspace {
 public:
  explicit VirtualLinkWorkspace(const VirtualLinkBalance& balance);

 private:
  friend class VirtualLinkBalance;
  struct Group {
    Eigen::MatrixXd H, E, Q;  ///< Hessian (or Jacobian); its eigen-decomposition Q diag(E) Q^T
    Eigen::LLT<Eigen::MatrixXd> llt;  ///< shifted Cholesky of H (groups above kEigenMax)
    Eigen::MatrixXd S;                ///< H + shift I
    Eigen::VectorXd g, step, dl, rhs, x, tmp;
  };
  std::vector<Group> groups_;  ///< per link group (sized n)
  BodyMotion bodies_;
  VirtualLinkFrames poses_, trial_, start_;
  std::vector<Vec3> wp_, wa_, wu_, fixed_v_;  ///< per point: position, arm, segment dL/dd,
                                              ///< velocity of a body point (m, m, -, m/s)
  std::vector<double> wlen_;                  ///< per point: segment distance |d| (m)
  std::vector<Vec3> w_P_, v_P_;  ///< per link: parent's angular velocity, origin velocity as
                                 ///< fixed on the parent
};

/// The balance rule for all virtual links of one SomatoSystem. Immutable once built (one object
/// serves any number of threads); the solves write only the state and the workspace. Example:
///   VirtualLinkBalance vl(system);
///   VirtualLinkWorkspace ws(vl);
///   system.setCoordinates(state, q);                     // skeletal q; link q = warm start
///   VirtualLinkReport r = vl.solvePoses(state, ws);      // writes the links' q, realizes Position
///   system.setSpeeds(state, u);                          // skeletal u
///   r = vl.solveSpeeds(state, ws);                       // writes the links' u, realizes Velocity
class VirtualLinkBalance {
 public:
  /// A link closer than this (m) to a neighbouring point of one of its wires (a junction
  /// pulled onto a via-point) is held there: the segment's length is r/2 + d^2/(2r) below r
  /// (the core segment rule, somato/core/paths/wire_kinematics.h).
  static constexpr double kContactRadius_m = kSegmentContactRadius_m;
  /// Groups with more unknowns than this use a shifted Cholesky (H + tau I, tau raised until
  /// positive definite) per Newton step instead of an eigen-decomposition.
  static constexpr int kEigenMax = 24;
  /// Throws std::invalid_argument if an option is out of range or nominal_tension_N has a
  /// wrong size.
  explicit VirtualLinkBalance(const SomatoSystem& system, VirtualLinkOptions options = {});

  /// The options the balance was made with.
  const VirtualLinkOptions& options() const { return options_; }
  /// Number of virtual links and their topology link indices.
  int count() const { return set_.linkCount(); }
  const std::vector<int>& links() const { return vl_link_; }
  /// The links, their path points and groups.
  const VirtualLinkSet& linkSet() const { return set_; }
  /// Per path (N_l, wires then cartilages): the spring constant k_i (N/m), reference length
  /// l0_i (m) and nominal tension T_nom,i (N) of the rule.
  const Eigen::VectorXd& stiffness() const { return k_; }
  const Eigen::VectorXd& referenceLength() const { return l0_; }
  const Eigen::VectorXd& nominalTension() const { return t_nom_; }
  /// Tension T_i (N) of the rule for path i at length l (m), and its derivative (N/m).
  double tension(int path, double length_m, double* dT_dl = nullptr) const;
  /// Whether a virtual link's rotation is part of the rule (some of its points off its origin).
  bool rotates(int vl) const { return set_.link(vl).rotates; }

  /// Solves the poses of all virtual links for the state's skeletal pose, starting from the
  /// state's current link poses; writes them into the state and realizes Stage::Position.
  /// Never throws for non-convergence: the report says what happened (the links keep the
  /// best iterate).
  VirtualLinkReport solvePoses(SimTK::State& state, VirtualLinkWorkspace& ws) const;

  /// With the links balanced (solvePoses) and the skeletal speeds set, solves and writes the
  /// links' speeds; realizes Stage::Velocity.
  VirtualLinkReport solveSpeeds(SimTK::State& state, VirtualLinkWorkspace& ws) const;

  /// One frame of a motion, as the analysis pipeline and `somato kinematics` run it: the
  /// skeletal coordinates of `q` (ncoord; its virtual-link entries are replaced by those of
  /// `q_links`, the previous frame's balanced links: the warm start) into `state`, solvePoses,
  /// then with `u` (ndof, the links' entries ignored; may be null) setSpeeds and solveSpeeds.
  /// On return `q_links` holds the state's coordinates (the links balanced). `scratch_q` is
  /// the merged q (kept by the caller, so no allocation per frame). Reports of both solves.
  struct FrameReport {
    VirtualLinkReport pose, speed;
  };
  FrameReport balanceFrame(SimTK::State& state, VirtualLinkWorkspace& ws, const Eigen::VectorXd& q,
                           const Eigen::VectorXd* u, Eigen::VectorXd& q_links,
                           Eigen::VectorXd& scratch_q) const;

  /// Conveniences with a workspace made for the call (it allocates).
  VirtualLinkReport solvePoses(SimTK::State& state) const;
  VirtualLinkReport solveSpeeds(SimTK::State& state) const;

  /// The balance residual g (size 6 count(), N m then N per link, in F) at a state realized
  /// to Stage::Position, and if J is given its Jacobian dg/d(dtheta, dp) (6 count() square).
  void residual(const SimTK::State& state, Eigen::VectorXd& g, Eigen::MatrixXd* J) const;
  /// The potential V (J) of the paths that touch a virtual link, at a state realized to
  /// Stage::Position (g is its gradient).
  double energy(const SimTK::State& state) const;

  /// Applies increments (size 6 count(): dtheta, dp per link, in F) to the links' poses in
  /// the state (for finite-difference checks); invalidates Stage::Position.
  void perturb(SimTK::State& state, const Eigen::VectorXd& delta) const;

 private:
  friend class VirtualLinkWorkspace;
  struct GroupInfo {
    int n = 0;           ///< unknowns: 6 per rotating link, 3 per point link
    bool convex = true;  ///< V convex: point links and wires only (no saddles)
  };
  enum class Derivative { None, Hessian, Jacobian };
  using Group = VirtualLinkWorkspace::Group;
  /// Body motion, the links' frames and the body points' positions (and velocities) of the
  /// paths of every group into ws.
  void readState(const SimTK::State& state, bool velocities, VirtualLinkWorkspace& ws) const;
  void writePoses(SimTK::State& state, const VirtualLinkFrames& poses) const;
  /// Per-path energy phi, tension T = phi', and dT/dl.
  void law(int row, double l, double* phi, double* T, double* dT) const;
  /// V (returned), gradient g (group-local, ground frame) and, as asked, the symmetric
  /// Hessian or the Jacobian of g into grp.H; with rate: grp.rhs = dg/dt from the skeletal
  /// points' velocities (links held still in ground). scale: sum |T|.
  double evaluate(int gi, VirtualLinkWorkspace& ws, const VirtualLinkFrames& poses, Derivative d,
                  bool rate, double* scale, Eigen::VectorXd& g) const;
  /// Newton from the given poses; returns converged; writes iterations and the reason.
  bool newton(int gi, VirtualLinkWorkspace& ws, VirtualLinkFrames& poses, int* iterations,
              double* residual, const char** why) const;
  /// Modified Newton / pseudo-inverse solve of grp.H x = -b into x (floor: relative
  /// eigenvalue floor; pinv: drop small eigenvalues instead of flooring them).
  void solveModified(Group& grp, const Eigen::VectorXd& b, Eigen::VectorXd& x, bool pinv) const;
  /// Shifted Cholesky solve (H + tau I) x = -b, tau >= tau_min the smallest of a geometric
  /// sequence that makes the matrix positive definite; returns tau.
  double solveShifted(Group& grp, const Eigen::VectorXd& b, Eigen::VectorXd& x,
                      double tau_min) const;

  const SomatoSystem& system_;
  VirtualLinkOptions options_;
  VirtualLinkSet set_;
  std::vector<int> vl_link_;    ///< per virtual link, topology link
  std::vector<int> vl_offset_;  ///< per virtual link, first unknown inside its group
  std::vector<GroupInfo> groups_;
  std::vector<Mat3> R_FM0_;  ///< per virtual link, default pose relative to its parent
  std::vector<Vec3> p_FM0_;
  Eigen::VectorXd k_, l0_, t_nom_;
  std::vector<PathLaw> laws_;  ///< per row of J: k_, l0_ and the kind (wire or cartilage)
};

}  // namespace somato
