// somato/plugin/forces/forces.h -- the force elements of forward dynamics (docs/method.md section
// 4): every wire and cartilage as a spring || damper along its path, muscles with an active tension
// input, as one Simbody force element (SimTK::Force::Custom).
//
// Sign convention: tensions are positive newtons (a wire pulls its points towards their
// neighbours along the path). A cartilage's "tension" is negative while it pushes. The
// generalized forces (size N_G, N or N m) of tensions T (size N_l) are
//     tau = -J^T T          (J = dl/du from somato/core/paths/wire_kinematics.h)
// which is exactly the point-force accounting: T along the one segment at an origin or end,
// T times the sum of the two unit directions at a via-point, on the bodies the points are
// fixed to (checked in tests/plugin/forces/test_forces.cpp against
// StateWireKinematics::generalizedForcesFromTensions).
//
// Force law per path: the core path law (somato/core/paths/path_law.h), s = l - l0 (stretch, m),
// ldot = lengthening speed (m/s), and for wires the toe region's engagement
// e = min(1, s / delta) (delta = 1 mm by default; e = 1 without):
//   muscle            T = a + max(0, e (k s + c ldot)) if s > 0, else a  (soft, active a >= 0)
//   tendon, ligament  T =     max(0, e (k s + c ldot)) if s > 0, else 0  (hard spring)
//   cartilage         T = k s + c ldot                                    (push and pull)
// Potential energy: elasticEnergy (the integral of e k s for wires, 1/2 k s^2 for cartilages).
// Path geometry: the core segment rule (somato/core/paths/wire_kinematics.h) with exact lengths
// (contact radius 0); the lateral stiffness below divides by max(segment length,
// kSegmentContactRadius_m).
// Energy budget (two auxiliary state variables z, integrated with the motion):
//   dissipated_J   = int (T_passive - k s+) ldot dt  (>= 0; = c ldot^2 while not clamped)
//   active_work_J  = int -a ldot dt                  (work of the active tensions on the body)
// so that  kinetic + potential + dissipated - active_work  is constant.
// Parameters and their defaults: resolveForceParameters() and docs/forward-dynamics.md.
//
// Evaluation: per path the points' positions and velocities come from Simbody's body poses
// and velocities; l, ldot and T follow, and the point forces go to Simbody as body spatial
// forces (no J is formed; Simbody's O(N) pass turns them into -J^T T).
//
// Quasi-static (massless) virtual links (the constructor with a paths model): the Simbody
// system has no virtual links; the element carries each link's pose X_FM (F = the parent
// body's frame) as 7 continuous state variables (unit quaternion, position in F) and
// obtains its velocity (w, v in F) from the massless-link rate balance  J_x^T T = 0  with the
// spring || damper tensions (VirtualLinkRateBalance, somato/plugin/virtual_links/link_rates.h:
// per group of links sharing paths, an active set for the tension-only clamp, a small
// regularising drag: ForceElementOptions::link_drag_fraction, link_drag_limits_rates). The
// links, their points and groups are a VirtualLinkSet (External poses), the one shared with the
// position balance of inverse dynamics. The net wrench of a balanced link is zero up to the
// drag's reaction, which its points' forces carry to the link's parent body.
// This needs damping on the paths through each link (a massless link on undamped springs is
// an algebraic constraint, not an ODE); see docs/forward-dynamics.md.
#pragma once

#include <somato/core/model/diagnostics.h>
#include <somato/core/model/status.h>
#include <somato/core/paths/path_law.h>
#include <somato/plugin/kinematics/kinematics.h>

#include <string>
#include <vector>

namespace somato {

/// The resolved force law of one path (a wire or a cartilage): the core PathLaw (kind,
/// stiffness N/m, damping N s/m, slack/rest length m, toe region m) with the path's name,
/// muscle flag and source. springTension, dampingCoefficient, passiveTension, elasticEnergy
/// (somato/core/paths/path_law.h) take it as it is.
struct PathForceParameters : PathLaw {
  std::string name;
  bool is_muscle = false;
  WireKind wire_kind = WireKind::Muscle;  ///< wires only
  SourceLocation where;
};

/// Documented physiological defaults (docs/forward-dynamics.md gives the sources).
struct ForceDefaults {
  /// Muscle passive stiffness when a muscle has max_isometric_force F0: the passive force
  /// reaches F0 at this strain (Thelen 2003: 0.6), linearised: k = F0 / (0.6 l_slack).
  static constexpr double kMusclePassiveStrainAtF0 = 0.6;
  /// Tendon strain at F0 (Zajac 1989: 0.033): k = F0 / (0.033 l_slack) when the tendon's
  /// coupled muscle has F0.
  static constexpr double kTendonStrainAtF0 = 0.033;
  /// Fallback stiffnesses (N/m) when neither the wire, the model's <defaults> nor F0 gives one.
  static constexpr double kMuscleStiffness_N_per_m = 2000;     // soft
  static constexpr double kTendonStiffness_N_per_m = 2.0e5;    // hard
  static constexpr double kLigamentStiffness_N_per_m = 1.0e5;  // hard (Woo 1991 ACL ~2.4e5)
  /// Damping fallback: c = k * this time constant (s), a documented engineering choice.
  static constexpr double kDampingTimeConstant_s = 0.01;
};

/// Resolves every path's parameters (wires in model order, then cartilages):
/// stiffness/damping: the element's own value, else the model's <defaults kind>, else the
/// ForceDefaults rules; slack/rest length: the element's value, else default_lengths_m[i]
/// (size N_l, the lengths at the default pose). Throws std::invalid_argument if
/// default_lengths_m has the wrong size. (Slack lengths no pose reaches are reported by
/// Simulation, which samples poses.)
std::vector<PathForceParameters> resolveForceParameters(const Model& model,
                                                        const Eigen::VectorXd& default_lengths_m);

/// Gives every wire without a toe region of its own (toe_stretch_m = 0) the toe region
/// toe_stretch_m (m; 0: none), as WireForceElement and StaticSolver apply their options.
void applyToeRegion(std::vector<PathForceParameters>& params, double toe_stretch_m);

struct ForceElementOptions {
  bool dampers = true;  ///< false: every damping coefficient is treated as 0
  /// Quasi-static virtual links: the regularising drag of a link, as a fraction of the
  /// largest damping coefficient of its group's paths (N s/m; N m s/rad with a 0.05 m lever
  /// for rotations). It fixes directions no damper sees (all paths slack, collinear paths)
  /// and slows the link there by this fraction; its power is counted as dissipated.
  double link_drag_fraction = 1e-4;
  /// Quasi-static virtual links: raise a group's drag to G / r, G (N/m) the lateral
  /// (geometric) stiffness sum T (1/a + 1/b) over its link points (a, b the adjacent segment
  /// lengths), r (1/s) the largest k/c of its paths. Without it a link held by taut paths
  /// relaxes sideways at G / (fraction c), up to ~3.5e5 /s on human53: a stiff mode that
  /// limited every explicit step. Its power is counted as dissipated too.
  bool link_drag_limits_rates = true;
  /// Toe region (m) of every wire whose parameters give none (PathForceParameters::
  /// toe_stretch_m = 0): spring and damper engage linearly over the first toe_stretch_m of
  /// stretch, so tensions are continuous at slack. Default 1 mm (tendons and ligaments have a
  /// toe region of a few percent strain, Zajac 1989; the value is a numerical choice that
  /// makes the human53 drop ~3x cheaper to integrate). 0: only the parameters' own (the
  /// linear law, T jumps by c ldot when a lengthening wire becomes taut).
  double toe_stretch_m = 1e-3;
};

/// The Simbody force element applying all wires and cartilages of a SomatoSystem. Create it
/// before the system's topology is (re)realized; the SomatoSystem must outlive it. The element
/// is immutable once built: each State holds its own workspace (a cache entry), so its
/// evaluations of several States (evaluate, generalizedForces, the link motions, energies) may
/// run in several threads. (Simbody 3.7's own realization of one System to Stage::Dynamics is
/// not concurrent: docs/architecture.md.)
///
///   WireForceElement forces(sys, params);        // adds a Force::Custom to sys
///   sys.updSystem().realizeTopology();
///   SimTK::State s = sys.makeDefaultState();
///   forces.setActiveTension(s, muscle, 50.0);    // N
class WireForceElement {
 public:
  /// params: size N_l (resolveForceParameters). Throws std::invalid_argument on a size
  /// mismatch.
  WireForceElement(SomatoSystem& system, std::vector<PathForceParameters> params,
                   ForceElementOptions options = {});
  /// Quasi-static virtual links: `system` has the bodies and joints of `paths_model` but
  /// none of its virtual links (they are massless and carried by this element); the paths
  /// (wires, cartilages, virtual links) are paths_model's. Throws std::invalid_argument if a
  /// body of the paths is not in `system` or a virtual link's parent is a virtual link.
  WireForceElement(SomatoSystem& system, const Model& paths_model,
                   std::vector<PathForceParameters> params, ForceElementOptions options = {});
  ~WireForceElement();
  WireForceElement(const WireForceElement&) = delete;
  WireForceElement& operator=(const WireForceElement&) = delete;

  const std::vector<PathForceParameters>& parameters() const;
  int size() const;  ///< N_l

  /// Sets the active tension (N, finite, >= 0) of wire `path` (must be a muscle) in the state
  /// (a discrete variable; invalidates Stage::Dynamics). Throws InputError naming the muscle
  /// and the state's time for NaN/negative values, std::invalid_argument for a non-muscle.
  void setActiveTension(SimTK::State& state, int path, double tension_N) const;
  /// All active tensions at once (size N_l; non-muscle entries must be 0).
  void setActiveTensions(SimTK::State& state, const Eigen::VectorXd& tensions_N) const;
  /// The active tensions (size N_l, N) stored in the state.
  const SimTK::Vector& activeTensions(const SimTK::State& state) const;

  /// Lengths (m), lengthening speeds (m/s), passive and total tensions (N) of a state
  /// realized to Stage::Velocity; every output has size N_l (resized if needed).
  void evaluate(const SimTK::State& state, Eigen::VectorXd& length_m,
                Eigen::VectorXd& speed_m_per_s, Eigen::VectorXd& passive_N,
                Eigen::VectorXd& total_N) const;
  /// The generalized forces tau = -J^T T (size N_G of the Simbody system) this element
  /// applies in the state (Stage::Velocity): its body forces through Simbody's J^T.
  Eigen::VectorXd generalizedForces(const SimTK::State& state) const;

  /// Quasi-static virtual links carried by this element (0 for the first constructor).
  int quasiStaticLinkCount() const;
  /// Name of quasi-static link k.
  const std::string& quasiStaticLinkName(int k) const;
  /// Pose X_FM of quasi-static link k (F = its parent's body frame, M = the link frame) and
  /// its velocity (w, v of M in F, expressed in F; rad/s, m/s) in a state realized to
  /// Stage::Velocity.
  void quasiStaticLinkMotion(const SimTK::State& state, int k, SimTK::Transform& X_FM,
                             SimTK::SpatialVec& V_FM) const;
  /// Sets the pose of quasi-static link k in the state (invalidates Stage::Position).
  void setQuasiStaticLinkPose(SimTK::State& state, int k, const SimTK::Transform& X_FM) const;
  /// Linearisation of the path forces for linearly implicit integrators (Simulation's
  /// IntegratorKind::Rosenbrock), in a state realized to Stage::Velocity. With J = dl/du of
  /// all paths (N_l x nu of the Simbody system; points on quasi-static links held fixed to the
  /// link's parent) and the slopes k_i = dT_i/dl_i (N/m) and c_i = dT_i/dldot_i (N s/m) of
  /// each path's force law at its present state (both 0 for a slack wire or a clamped
  /// damper), writes
  ///     K_gen = J^T diag(k) J,   C_gen = J^T diag(c) J      (nu x nu, resized)
  /// in the units of u (N/m, N m/rad, ...): the generalized damping is exactly
  /// -d tau/du = C_gen; -d tau/dq ~ K_gen N^-1 leaves out the geometric term (dJ/dq)^T T.
  /// Each J row is formed only on the DOFs between the path's bodies (tree path), from
  /// Simbody's system Jacobian.
  void tensionLinearization(const SimTK::State& state, Eigen::MatrixXd& K_gen,
                            Eigen::MatrixXd& C_gen) const;
  /// Poses and velocities of all quasi-static links at once (quasiStaticLinkMotion for every
  /// k, with one evaluation of the paths); vectors resized to quasiStaticLinkCount().
  void quasiStaticLinkMotions(const SimTK::State& state, std::vector<SimTK::Transform>& X_FM,
                              std::vector<SimTK::SpatialVec>& V_FM) const;
  /// Elastic energy (J) of all paths (Stage::Position).
  double potentialEnergy(const SimTK::State& state) const;
  /// Integrated dissipated energy (J) and work of the active tensions (J) in the state.
  double dissipatedEnergy(const SimTK::State& state) const;
  double activeWork(const SimTK::State& state) const;
  /// Index in state.getZ() of the dissipated energy integral; the active work is the next.
  int energyIntegralZIndex(const SimTK::State& state) const;
  /// Switches the whole element off (or on) in the state (Simbody's per-state force
  /// disabling; invalidates Stage::Instance). For baselines and experiments.
  void setDisabled(SimTK::State& state, bool disabled) const;
  /// Resets both energy integrals to 0 in the state.
  void resetEnergyIntegrals(SimTK::State& state) const;
  /// Ok, or NumericalFailure with the last problem found while evaluating this state
  /// (non-finite length, speed or tension: names the path and the time). Each State (and each
  /// integrator's work state) keeps its own; a copied State carries it along.
  const Status& problem(const SimTK::State& state) const;

  class Impl;

 private:
  Impl* impl_ = nullptr;  // owned by the Simbody force subsystem
  const SimTK::GeneralForceSubsystem* subsystem_ = nullptr;
  SimTK::ForceIndex index_;
};

}  // namespace somato
