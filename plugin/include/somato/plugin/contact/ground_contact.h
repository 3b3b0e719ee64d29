// somato/plugin/contact/ground_contact.h -- ground reactions predicted without force plates
// (docs/ground-contact.md), as in AnyBody (Fluit et al. 2014, J Biomech 47:2321; Skals et al.
// 2017, Multibody Syst Dyn 39:175): the model's contact points (Model::contact_points, e.g.
// heel, metatarsal heads, hallux) push on a flat floor with unilateral normal forces inside a
// linearised friction cone, and those forces are extra pull-only unknowns of the same force
// distribution as the wires (core/distribution/force_distribution.h).
//
// Notation: G = ground; n = unit floor normal (in G); the floor is {p : n . p = h_floor}.
// P = a contact point, fixed on body B (p_BP in B's frame); p_GP its position, v_GP its
// velocity (both in G), J_P its 3 x N_G station Jacobian (v_GP = J_P u; u = Simbody's
// generalized speeds = somato's DOF order, plugin/system/system.h).
//
// Unknowns. Each point has K friction-pyramid edges d_k = n + mu (cos phi_k t1 + sin phi_k t2)
// (phi_k = 2 pi (k-1) / K, t1, t2 unit tangents of the floor; t1 = X projected on the floor,
// t2 = t1 x n: for human53's Y-up floor t1 = +X anterior, t2 = +Z right). An edge force
// lambda_k d_k (lambda_k >= 0, N) has normal component lambda_k and a tangential one of
// mu lambda_k, so any combination sum lambda_k d_k lies inside the Coulomb cone |f_t| <= mu f_n
// (the pyramid is inscribed in the cone). Its generalized force is J_P^T d_k lambda_k.
//
// Contact detection and strength. A point's strength factor s in [0, 1] is the product of C1
// ramps (3t^2 - 2t^3) in its height h = n . p_GP - h_floor and speed |v_GP - v_floor| relative
// to the floor's surface (v_floor = 0 but on a treadmill; defaults below):
// full (1) for -depth_full <= h <= height_full and |v| <= speed_full, zero for h >= height_zero,
// h <= -depth_zero or |v| >= speed_zero. Each edge unknown x_e has the constant capacity
// F_e = strength_body_weight * body weight (N) and the edge force is lambda_e = s_e x_e, so
// the row of the unknown x_e is
//     j_e = -s_e d_e^T J_P              (1 x N_G; tau = -j_e^T x_e = J_P^T d_e lambda_e)
// and x_e is a pull-only path (0 <= x_e <= F_e) whose criterion term is (x_e / F_e)^2 =
// (lambda_e / (s_e F_e))^2: AnyBody's strength-ramped contact "muscles". Because the ramp is
// in the rows, F_e (the weight scale and the upper bound) is the same in every frame; a point
// out of contact (s = 0) has zero rows, and any criterion that penalises x sets x_e = 0.
//
// Example (the lead's pipeline; J and tau_G as for the wires):
//   GroundContactOptions options;                  // motion without a floor reference (BVH):
//   options.floor_height_m = estimateFloorHeight(lowest_per_frame);   // first pass, see below
//   GroundContact contact(system, options);        // once: constant, shareable by threads
//   GroundContactFrame frame;                      // one per thread
//   DistributionProblem problem = makeDistributionProblem(model);
//   for (int e = 0; e < contact.edgeCount(); ++e) {   // append the unknowns to the paths
//     problem.kind.push_back(PathKind::PullOnly);
//     problem.names.push_back(contact.unknownNames()[e]);
//     // max_force_N (and an upper bound, where the problem has one) <- contact.capacity_N()[e]
//   }
//   per frame: system.setCoordinates(state, q); system.setSpeeds(state, u);
//              system.system().realize(state, SimTK::Stage::Position);
//              contact.evaluate(state, frame);    // frame.rows: N_c x N_G
//              J_all = [J; frame.rows];           // stack the rows under the wires' rows
//              x = solve(J_all, tau_G).tension_N.tail(contact.edgeCount());
//              GroundReaction grf; contact.resolve(frame, x, grf);   // per foot F, CoP, T_n
#pragma once

#include <somato/core/paths/wire_kinematics.h>
#include <somato/plugin/system/system.h>

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <limits>
#include <string>
#include <vector>

namespace somato {

/// Settings of the ground contact (defaults and their sources in docs/ground-contact.md).
struct GroundContactOptions {
  Vec3 floor_normal_G = Vec3::UnitY();  ///< floor normal in G (normalised; human53: Y up)
  double floor_height_m = 0;            ///< the floor is n . p = floor_height_m
  double friction_coefficient = 0.5;    ///< mu (AnyBody's FrictionCoefficient default)
  int pyramid_edges = 4;                ///< K >= 3 edges of the friction pyramid per point
  /// Height ramp (m above the floor): full strength up to height_full_m, none from
  /// height_zero_m (AnyBody's LimitDistHigh = 0.04 m).
  double height_full_m = 0.01;
  double height_zero_m = 0.04;
  /// Depth ramp (m below the floor; a point deep under the floor is a tracking error, not a
  /// contact): full strength down to depth_full_m, none from depth_zero_m (AnyBody's
  /// LimitDistLow = -0.10 m).
  double depth_full_m = 0.09;
  double depth_zero_m = 0.10;
  /// Speed ramp (m/s, |v_GP|): full strength up to speed_full, none from speed_zero
  /// (AnyBody's LimitVelHigh = 0.8 m/s).
  double speed_full_m_per_s = 0.4;
  double speed_zero_m_per_s = 0.8;
  /// Velocity of the floor's surface in G (m/s; tangential to the floor): a treadmill's belt.
  /// The speed of the ramp is the point's speed relative to it, |v_GP - v_floor|, so a foot
  /// standing on a moving belt is in contact. Zero (the default) for a floor at rest.
  Vec3 floor_velocity_G_m_per_s = Vec3::Zero();
  /// Capacity F_e of every edge unknown, as a fraction of the body weight (total mass x |g|).
  double strength_body_weight = 1.0;
  /// The contact points used (names of Model::contact_points); empty = all of them.
  std::vector<std::string> points;
};

/// A group of contact points reported together ("foot"): the points on bodies of one
/// Body::region (or one body, if its region is empty), named after the group's body nearest
/// the root (human53: foot_r, foot_l).
struct ContactFoot {
  std::string name;
  std::vector<int> points;  ///< indices into GroundContact::pointNames()
};

/// Per-frame workspace and output of GroundContact::evaluate (one per thread; sized on first
/// use, no allocation afterwards). N_p points, N_c = N_p K unknowns (point-major: the K edges
/// of point 0, then of point 1, ...).
struct GroundContactFrame {
  SparseMatrixRM rows;             ///< N_c x N_G rows j_e = -s_e d_e^T J_P (fixed sparsity)
  Eigen::VectorXd edge_strength;   ///< N_c, s_e in [0, 1] (lambda_e = s_e x_e)
  Eigen::VectorXd point_strength;  ///< N_p, s of each point
  Eigen::VectorXd height_m;        ///< N_p, n . p_GP - floor height (m)
  Eigen::VectorXd speed_m_per_s;   ///< N_p, |v_GP - v_floor| relative to the floor (m/s)
  std::vector<Vec3> p_GP_m;        ///< N_p positions in G (m)
  std::vector<Vec3> v_GP_m_per_s;  ///< N_p velocities in G (m/s)
  PoseGeometry pose;               ///< scratch of evaluate(state, ...)
  Eigen::VectorXd u;               ///< scratch of evaluate(state, ...): speeds (N_G)
  double floor_height_m = 0;       ///< the floor of the last evaluate (m, along the normal)
};

/// The reaction of one foot (or of all points) in G.
struct FootReaction {
  Vec3 force_G_N = Vec3::Zero();  ///< total force (N)
  /// Centre of pressure on the floor (m): the point c of the floor where the foot's wrench is
  /// the force plus a moment along n only. If the normal force is <= 1e-9 body weights (no
  /// contact) it is undefined: c is then the foot's points' centroid projected on the floor
  /// and `loaded` is false.
  Vec3 cop_G_m = Vec3::Zero();
  double free_moment_Nm = 0;  ///< moment about n at the CoP (N m; 0 when unloaded)
  bool loaded = false;
};

/// Ground reaction of one frame (GroundContact::resolve).
struct GroundReaction {
  std::vector<Vec3> point_force_G_N;  ///< N_p, sum_k lambda_k d_k of each point (N)
  Eigen::VectorXd edge_force_N;       ///< N_c, lambda_e = s_e x_e (N)
  std::vector<FootReaction> feet;     ///< per GroundContact::feet()
  FootReaction total;                 ///< all points together
};

/// A floor height (m, along the floor normal) for a motion recorded without a floor reference
/// (BVH, retargeted motion): the `quantile` (linear between order statistics) of the
/// per-frame lowest contact-point elevations n . p_GP (m; e.g. GroundContactFrame::height_m
/// minimum of each frame evaluated with floor_height_m = 0). A foot in stance has its lowest
/// point on the floor; a low quantile rather than the minimum ignores a few frames of
/// tracking error below it. Throws std::invalid_argument if `lowest_m` is empty or has a
/// non-finite value, or quantile is outside [0, 1].
double estimateFloorHeight(std::vector<double> lowest_m, double quantile = 0.05);

/// The contact model of one system: constant after construction (thread-safe to share).
class GroundContact {
 public:
  /// Throws std::invalid_argument if an option is out of range (normal zero, mu < 0, K < 3,
  /// a ramp with full >= zero or negative, strength <= 0, a floor velocity that is not finite
  /// or not tangential to the floor), names an unknown contact point, or the model has no
  /// contact points.
  explicit GroundContact(const SomatoSystem& system, GroundContactOptions options = {});

  const GroundContactOptions& options() const { return options_; }
  int pointCount() const { return static_cast<int>(point_names_.size()); }
  int edgeCount() const { return pointCount() * options_.pyramid_edges; }  ///< N_c
  int ndof() const { return ndof_; }
  const std::vector<std::string>& pointNames() const { return point_names_; }
  /// N_c names "grf_<point>_e<k>", k = 1..K, for result files.
  const std::vector<std::string>& unknownNames() const { return unknown_names_; }
  /// N_c constant capacities F_e (N): criterion scale (max_force_N) and upper bound of x_e.
  const Eigen::VectorXd& capacity_N() const { return capacity_N_; }
  /// The K edge directions d_k in G (|d_k| = sqrt(1 + mu^2), n . d_k = 1), the same for
  /// every point; unknown e = c K + k uses d_k.
  const std::vector<Vec3>& edgeDirections_G() const { return edge_dir_G_; }
  const std::vector<ContactFoot>& feet() const { return feet_; }
  double bodyWeight_N() const { return body_weight_N_; }
  /// The sparsity of the rows (values 0): the DOFs on the path from ground to each body.
  const SparseMatrixRM& rowPattern() const { return pattern_; }

  /// Strength factor of a point at height h (m) and speed |v - v_floor| (m/s): the ramps above.
  double strength(double height_m, double speed_m_per_s) const;

  /// Fills `frame` from link poses and DOF axes in G (`pose`, from
  /// SomatoSystem::fillPoseGeometry) and generalized speeds `u` (N_G). Throws
  /// std::invalid_argument on a wrong size.
  /// `floor_height_m` (m along the normal) replaces options().floor_height_m for this frame
  /// (NaN: the option's), e.g. a floor found from the motion.
  void evaluate(const PoseGeometry& pose, const Eigen::VectorXd& u, GroundContactFrame& frame,
                double floor_height_m = std::numeric_limits<double>::quiet_NaN()) const;
  /// Same from a state realized to at least Stage::Position (speeds read from the state).
  void evaluate(const SimTK::State& state, GroundContactFrame& frame,
                double floor_height_m = std::numeric_limits<double>::quiet_NaN()) const;

  /// The 3 x N_G station Jacobian J_P of point `point` at `pose` (dense; for tests/reports).
  Eigen::MatrixXd stationJacobian(const PoseGeometry& pose, int point) const;

  /// Forces from the solved unknowns x (N_c, as returned by the distribution, 0 <= x <= F):
  /// lambda = s x, per point, per foot and in total, with CoP and free moment, in G, for the
  /// frame last evaluated. Throws std::invalid_argument on a wrong size.
  void resolve(const GroundContactFrame& frame, const Eigen::VectorXd& x,
               GroundReaction& out) const;

 private:
  void reduce(const GroundContactFrame& frame, const GroundReaction& r,
              const std::vector<int>& points, FootReaction& out) const;

  const SomatoSystem& system_;
  GroundContactOptions options_;
  int ndof_ = 0;
  double body_weight_N_ = 0;
  std::vector<std::string> point_names_, unknown_names_;
  std::vector<int> point_link_;     ///< topology link of each point
  std::vector<Vec3> p_LP_m_;        ///< position in the link frame
  std::vector<std::vector<int>> point_dofs_;  ///< ascending DOFs moving each point
  std::vector<Vec3> edge_dir_G_;
  Eigen::VectorXd capacity_N_;
  std::vector<ContactFoot> feet_;
  std::vector<int> all_points_;  ///< 0 .. N_p - 1
  SparseMatrixRM pattern_;
};

}  // namespace somato
