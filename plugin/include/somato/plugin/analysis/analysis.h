// somato/plugin/analysis/analysis.h -- the analysis pipeline: a motion in; per frame inverse
// dynamics, balanced virtual links and force distribution; generalized forces, tensions, metrics
// and per-frame statuses out. `somato inverse-dynamics` and `somato distribute` are this object
// plus argument parsing and file writing.
//
// Model and data: an Analysis is built once from a SomatoSystem and AnalysisOptions and is
// immutable (const methods only); everything a frame mutates -- the Simbody state, the
// virtual-link warm start, the solvers' scratch and warm-start state -- lives in an
// AnalysisWorkspace, one per thread or per stream of frames.
//
// A whole motion (run):
//   1. prepare: read the pose table, map it onto the model, filterMotion (core/motion/filter.h);
//      gather the external loads of AnalysisOptions::loads (somato table, OpenSim
//      ExternalLoads, C3D force platforms with a given or an automatic plate assignment),
//      rename their bodies (body_map) and resample them onto the motion's frames;
//   2. every frame through analyzeFrame, in order, with one workspace.
// One frame (analyzeFrame), in this order:
//   1. the skeletal pose q; the virtual links start from the workspace's last balanced pose
//      (the previous frame's); VirtualLinkBalance::solvePoses
//      (plugin/virtual_links/virtual_links.h);
//   2. the skeletal speeds u; VirtualLinkBalance::solveSpeeds;
//   3. the frame's external loads turned into ground vectors with the balanced pose;
//   4. InverseDynamics::compute: tau_G (N_G; N m, N) (plugin/dynamics/inverse_dynamics.h);
//   5. if distribution methods are given: the length Jacobian J and lengthening speeds
//      (StateWireKinematics), tau_G with the residual rows zeroed
//      (core/distribution/residual_rows.h); the physiological preset's passive nominal tensions
//      from the path law; with predicted ground contact the contact rows stacked under J
//      (plugin/contact/ground_contact.h) and the root rows kept; per method
//      ForceDistributor::solve (core/distribution/force_distribution.h) and the checks
//      (DistributionChecks) from J, T and tau_G.
// A frame never throws: an exception in steps 1-5 becomes the frame's status (code
// InverseDynamicsFailed, its message); virtual links that do not balance leave the code
// Solved with a message "virtual links: ...".
//
// Example:
//   SomatoSystem system(loadModel("models/human53.xml"));
//   AnalysisOptions options;   // the physiological preset (DistributionPreset)
//   options.distribution.methods = {{"pow2", DistributionFormulation::WeightedSquares,
//                                    DistributionSolver::ActiveSet}};
//   options.ground.predict = true;  // no force plates: predicted ground contact
//   // the paper's relaxed QP instead: options.distribution.preset = DistributionPreset::Paper;
//   //   methods = {{"qp", DistributionFormulation::RelaxedQP, DistributionSolver::ActiveSet}}
//   const Analysis analysis(system, options);
//   const AnalysisResult r = analysis.run("out/demo/motion.sto");
//   r.tau_G;                            // frames x N_G (N m, N)
//   r.distributions[0].tension_N;       // frames x N_l (N, positive pulls)
//   for (const FrameStatus& s : r.distributions[0].status) if (!s.ok()) std::cerr << s.str();
#pragma once

#include <somato/core/distribution/force_distribution.h>
#include <somato/core/distribution/residual_rows.h>
#include <somato/core/model/diagnostics.h>
#include <somato/core/model/frame_status.h>
#include <somato/core/motion/external_loads.h>
#include <somato/core/motion/filter.h>
#include <somato/core/paths/muscle_curves.h>
#include <somato/plugin/contact/ground_contact.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/forces/forces.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/system/system.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace somato {

/// Which body stands on which C3D force platform.
struct PlateAssignmentSpec {
  /// Given assignment: 1-based platform number -> body (C3dLoadOptions::plate_bodies).
  std::vector<std::pair<int, std::string>> plates;
  /// Automatic assignment instead (assignPlatesToBodies): every contact goes to the nearest
  /// candidate body.
  bool automatic = false;
  /// Candidates; empty = the model's skeletal bodies named calcn* or foot* (any case). The
  /// bodies of candidate_markers are added.
  std::vector<std::string> candidate_bodies;
  /// body -> C3D markers whose centroid is that candidate's point; other candidates use
  /// their body origin along the motion.
  std::vector<std::pair<std::string, std::vector<std::string>>> candidate_markers;
  /// Contact threshold (N) and largest median CoP distance (m).
  PlateAssignmentOptions thresholds;
};

/// Where the external loads of a motion come from (any combination; none = no loads).
/// docs/inverse-dynamics.md, "External loads".
struct ExternalLoadsSpec {
  std::string somato_table_path;  ///< somato's <body>.fx table (.sto), "" = none
  std::string opensim_xml_path;   ///< OpenSim ExternalLoads .xml, "" = none
  std::string opensim_data_path;  ///< its data file; "" = the XML's <datafile>
  std::string c3d_path;           ///< C3D force platforms, "" = none (then `plates` applies)
  PlateAssignmentSpec plates;
  /// Renames the loads' bodies (applied-to and expressed-in) onto the model's: from -> to.
  std::vector<std::pair<std::string, std::string>> body_map;
  /// C3D lab -> model axes: a labToModelRotation spec ("z-up", "up=+z,forward=-y", 9
  /// numbers), or "auto" / "auto,up=A": detected from the C3D's markers against the model's
  /// at its default pose (detectLabFrameInTrial; labels without subject prefixes matched to
  /// the model's marker names; with up=A only forward is detected).
  std::string lab_frame = "z-up";
  Vec3 lab_origin_m = Vec3::Zero();  ///< C3D lab origin in model coordinates (m)
  double cutoff_Hz = 0;              ///< low-pass of the loads (Hz); 0 = none
};

/// One force-distribution method of a run.
struct DistributionMethod {
  std::string tag;  ///< names the method in results and messages ("pow2", "lp", "qp", "min-max")
  DistributionFormulation formulation = DistributionFormulation::WeightedSquares;
  DistributionSolver solver = DistributionSolver::ActiveSet;
};

/// Which problem the force distribution solves (docs/force-distribution.md, "Presets").
enum class DistributionPreset {
  /// Muscles bounded 0 <= T <= F_max; passive tissues (ligaments, cartilages, tendons that do
  /// not continue a muscle) held at their path-law tension T_s(l, l-dot) by a deviation cost;
  /// a tendon that continues its muscle at a shared point carries the muscle's tension
  /// (series); reserve actuators on every skeletal DOF but the root's; virtual-link rows
  /// balanced exactly; only the root's six rows residual. Criterion forms only
  /// (WeightedSquares, WeightedCubes, MinMax).
  Physiological,
  /// The paper's problem as written (docs/method.md section 5): constant T_s (0 unless
  /// given), a_f = 1, no upper bounds, the residual rows of AnalysisOptions::residual_rows;
  /// any formulation.
  Paper,
};

/// The constants of the physiological preset (docs/force-distribution.md, "Physiological
/// preset", gives the reasons for the defaults).
struct PhysiologicalOptions {
  /// Passive tissue i (stiffness k_i) costs passive_weight ((T_i - T_s,i) / (k_i delta))^2:
  /// delta (m) is the unmeasured deformation that costs as much as one muscle at F_max
  /// (wires: ligaments, tendons without a muscle; docs/force-distribution.md gives the reasons).
  double passive_deformation_m = 2.5e-4;
  /// The same for cartilages (m; they carry the joint loads a rigid-body pose cannot resolve).
  double cartilage_deformation_m = 1e-3;
  double passive_weight = 1;
  /// Reserve actuators: R_j costs (R_j / R_opt)^2, R_opt in N m (rotational DOF) or N
  /// (translational DOF of an interior free joint).
  double reserve_optimal_torque_Nm = 1;
  double reserve_optimal_force_N = 10;
  /// A tendon coupled to a muscle that leaves a virtual link (a furcation: its tension is
  /// set by the link's balance) costs ((T / (scale F_max,muscle))^2 with this scale.
  double link_tendon_scale = 10;
  /// A virtual link on a bone is held at its place by the wrap over that bone (the anchor of
  /// its balance, plugin/virtual_links): the distribution may put a reaction force between
  /// link and bone at the link's origin -- a residual on the link's three translational rows
  /// -- at cost (F / this)^2 per component (N). 0: the link rows are hard (exact balance by
  /// the paths alone). Links whose parent is ground or another link are always hard.
  double link_reaction_force_N = 100;
  bool bound_muscles = true;  ///< T <= F_max (false: T >= 0 only)
  /// Active force-length-velocity with a rigid tendon (OpenSim's "physiological" static
  /// optimisation, core/paths/muscle_curves.h): per frame a muscle's F_max (its bound and its
  /// criterion normaliser) becomes F_max fl(l~) fv(v~) cos(alpha) at the fibre length and
  /// speed of its musculotendon unit (core/model/musculotendon.h: the muscle wire and its
  /// coupled tendons). Muscles without
  /// optimal_fiber_length take the estimate below, or keep F_max if estimation is off.
  bool force_length_velocity = false;
  /// A muscle without optimal_fiber_length: l_opt = its muscle wire's length at the default
  /// pose (the wire is the belly; the fibre at its optimum in the anatomical position),
  /// l_ts = the unit's other wires at the default pose; pennation 0, v_max 10 l_opt/s.
  bool estimate_fiber_lengths = true;
  MuscleCurveParams curves;  ///< curve shapes and capacity floor (the lengths are per muscle)
};

/// The force distribution of a run: its methods and the problem's constants.
struct DistributionSettings {
  std::vector<DistributionMethod> methods;  ///< empty: inverse dynamics only
  double default_max_force_N = 1000;        ///< F_max of paths without one (N)
  double w_LP = 1e8;                        ///< DistributionProblem::w_LP
  double w_QP = 1e6;                        ///< DistributionProblem::w_QP
  double w_residual = 1e2;                  ///< DistributionProblem::w_residual
  /// Paper preset only (the physiological preset takes T_s from the path law and refuses these):
  std::optional<double> nominal_tension_N;  ///< one constant T_s for every path (N); none = 0
  NominalTensionCallback nominal_tension;   ///< optional per-frame T_s (overrides the constant)
  DistributionOptions solver;               ///< tolerances, iteration limits, warm start
  DistributionPreset preset = DistributionPreset::Physiological;
  PhysiologicalOptions physiological;  ///< the Physiological preset's constants
};

/// Everything an Analysis is built from besides the system. Plain data.
/// Ground reactions predicted without force plates (docs/ground-contact.md): the model's
/// contact points become extra unknowns of the physiological distribution.
struct GroundContactSettings {
  bool predict = false;  ///< `--grf predict`
  GroundContactOptions contact;
  /// The floor from the motion instead of contact.floor_height_m (motion capture and
  /// retargeting rarely put the floor at exactly 0, and a retargeted floor drifts): per frame
  /// the height of the lowest contact point that stands still (speed <= the contact's
  /// speed_full_m_per_s), and the floor at the floor_percentile of these heights (the median:
  /// stance points then lie within the full-strength band above and below it).
  bool floor_from_motion = true;
  double floor_percentile = 0.5;
  /// With predicted contact the root's six rows are penalised like reserves: cost
  /// (r / R_root)^2 with R_root in N (forces) and N m (moments).
  double root_optimal_force_N = 1;
  double root_optimal_moment_Nm = 1;
};

struct AnalysisOptions {
  MotionFilterOptions filter;  ///< resampling and low-pass of the motion
  ExternalLoadsSpec loads;     ///< external loads of run(motion_path) / prepare()
  DistributionSettings distribution;
  /// Rows of tau_G not distributed, paper preset (the physiological preset uses Root).
  ResidualRows residual_rows = ResidualRows::FreeJoints;
  VirtualLinkOptions virtual_links;                       ///< the balance rule's parameters
  GroundContactSettings ground;  ///< predicted ground reactions (physiological preset only)
};

/// One external load of one frame as its source gives it: vectors expressed in body frames.
struct SourceLoad {
  int link = -1;        ///< body acted on (topology link; InverseDynamics::loadLink)
  int force_link = -1;  ///< link whose frame expresses force and torque (-1: ground)
  int point_link = -1;  ///< link whose frame expresses the point (-1: ground)
  bool has_force = true, has_point = false, has_torque = false;
  Vec3 force_N = Vec3::Zero();    ///< force (N) in force_link's frame
  Vec3 point_m = Vec3::Zero();    ///< point of application (m) in point_link's frame; without
                                  ///< a point the body origin
  Vec3 torque_Nm = Vec3::Zero();  ///< free moment (N m) in force_link's frame
};

/// The automatic plate assignment of a prepared motion (for reports).
struct PlateAssignmentReport {
  std::string file;                     ///< the C3D file
  std::vector<std::string> body, what;  ///< per candidate: body, how its point was made
  PlateAssignment assignment;           ///< contacts (candidate indices) and warnings
  /// One line per assigned contact: "<file>: force platform 1, 0.57-1.15 s: on 'foot_l'
  /// (body origin, median distance to the CoP 0.05 m)".
  std::vector<std::string> lines() const;
};

/// A motion ready to analyse: on a uniform grid, smoothed, with its external loads.
struct AnalysisInput {
  std::string label;      ///< the motion file (for messages)
  FilteredMotion motion;  ///< virtual-link entries are ignored (the balance replaces them)
  /// Per load: its constant part (links, which parts it has) and, per frame, its values:
  /// frames x 9 (force N, point m, torque N m, each in its frame).
  std::vector<SourceLoad> loads;
  std::vector<Eigen::MatrixXd> load_values;
  std::vector<std::string> load_labels;  ///< per load: the body, or body_<name> when several
                                         ///< loads act on one body
  std::optional<PlateAssignmentReport> plate_assignment;  ///< with automatic plates
  std::vector<Diagnostic> warnings;                       ///< from reading the motion and the loads
  /// Predicted ground contact: the floor height (m, along the floor normal) used, and how it
  /// was chosen (for reports).
  double floor_height_m = 0;
  std::string floor_decision;
  /// With a detected C3D lab frame (ExternalLoadsSpec::lab_frame "auto"): the decision.
  std::string lab_decision;
};

/// One frame of motion and loads (analyzeFrame). Sizes are checked.
struct FrameInput {
  int index = 0;                  ///< frame number (messages, DistributionFrame::index)
  double floor_height_m = 0;      ///< predicted ground contact: the floor (AnalysisInput)
  double time_s = 0;              ///< the frame's time (s); the state's time
  Eigen::VectorXd q;              ///< ncoord pose coordinates (rad, m); virtual links ignored
  Eigen::VectorXd u;              ///< ndof generalized speeds (rad/s, m/s); virtual links ignored
  Eigen::VectorXd udot;           ///< ndof accelerations (rad/s^2, m/s^2)
  std::vector<SourceLoad> loads;  ///< external loads of the frame (may be empty)
};

/// Checks of one frame's distribution, computed by the analysis from J, T, tau_G and the
/// solver's reserves (distributionMetricLabels explains each).
struct DistributionChecks {
  double balance_rel = 0;     ///< ||tau + J^T T - R|| on the distributed DOFs / ||tau_G||
  double max_activation = 0;  ///< largest T / F_max of a muscle (F_max of the frame)
  int over_failure = 0;       ///< passive paths beyond their failure load
  double reserve_max = 0;     ///< largest |R| on a distributed skeletal DOF (N m or N)
  double root_force_N = 0;    ///< norm of the root residual's force
  double root_moment_Nm = 0;  ///< norm of the root residual's moment
};

/// What one frame gave (analyzeFrame). Reused frame after frame without allocation.
struct FrameResult {
  /// Inverse dynamics: Solved, or InverseDynamicsFailed with the exception's text; a message
  /// "virtual links: ..." if the links did not balance.
  FrameStatus status;
  VirtualLinkReport vl_pose, vl_speed;      ///< the balance of poses and speeds
  Eigen::VectorXd q;                        ///< ncoord coordinates with the balanced links
  Eigen::VectorXd u;                        ///< ndof speeds with the balanced links
  Eigen::VectorXd tau_G;                    ///< ndof (N m, N); NaN if inverse dynamics failed
  double virtual_row_max_abs = 0;           ///< InverseDynamics::virtualLinkRowMaxAbs (round-off)
  std::vector<ExternalLoad> applied_loads;  ///< per load, in ground
  /// Per distribution method: the solver's result (valid when the code of
  /// distribution_status is not InverseDynamicsFailed) and the frame's status for that
  /// method: the distribution's code; message "<status>: <reason>" when not solved, the
  /// inverse dynamics message appended after "; ".
  std::vector<DistributionResult> distribution;
  std::vector<FrameStatus> distribution_status;
  std::vector<DistributionChecks> checks;  ///< per distribution method
  std::vector<GroundReaction> ground;      ///< per method, with predicted ground contact
  /// With force-length-velocity: the frame's F_max per unknown (N; muscles' capacities);
  /// empty otherwise.
  Eigen::VectorXd max_force_N;
};

/// The results of one method over a motion.
struct DistributionRun {
  DistributionMethod method;
  Eigen::MatrixXd tension_N;        ///< frames x N_l (N); NaN rows where the solver gave none
  Eigen::MatrixXd metrics;          ///< frames x distributionMetricLabels(); failed: status 6
  std::vector<FrameStatus> status;  ///< per frame
  /// frames x ndof: r = tau_G + J^T T (N m, N), what the paths do not produce: the reserve
  /// actuators on distributed DOFs (Analysis::reserveDofs), the residuals on the root's
  /// (Analysis::residualDofs); NaN rows where the solver gave none.
  Eigen::MatrixXd residual;
  /// Predicted ground contact: frames x groundReactionLabels() (per foot force N, centre of
  /// pressure m, free moment N m, in ground); empty otherwise.
  Eigen::MatrixXd ground_reaction;
  /// frames x ndof: the generalized forces the tissues and reserves provide (N m, N), tau_G
  /// with the predicted ground reaction applied (tau_G + J_c^T x); = tau_G without it.
  Eigen::MatrixXd joint_torque;
  int failedFrames() const;  ///< frames whose status is not ok()
};

/// Columns of DistributionRun::metrics: status (StatusCode), iterations, time_s (solve wall
/// time, s), torque_residual_sq, tension_deviation_sq (N^2), at_bound, objective,
/// kkt_residual (DistributionResult's fields); then, computed by the analysis from J, T and
/// tau_G: balance_rel (||tau + J^T T - R|| over the distributed DOFs, R the solver's
/// reserves, relative to ||tau_G||: the balance holds when this is round-off),
/// max_activation (largest T / F_max of a muscle), over_failure (passive paths loaded beyond
/// their failure load, failureLoadN: wires in tension, cartilages in compression),
/// reserve_max (largest |R| on a distributed skeletal DOF; N m or N), root_force_N and
/// root_moment_Nm (norms of the root residual's force and moment).
const std::vector<std::string>& distributionMetricLabels();

/// The results of a run, per frame of the motion's uniform grid.
struct AnalysisResult {
  /// time, coordinates and speeds with the virtual links balanced, accelerations as filtered.
  FilteredMotion motion;
  Eigen::MatrixXd tau_G;            ///< frames x ndof (N m, N); NaN rows: failed frames
  std::vector<FrameStatus> status;  ///< per frame, inverse dynamics (FrameResult::status)
  std::vector<VirtualLinkReport> vl_pose, vl_speed;  ///< per frame
  double max_virtual_row = 0;  ///< largest virtual_row_max_abs over the frames
  /// Applied external loads in ground, per frame: per load 9 columns force (N), point (m),
  /// moment (N m); load_labels name the loads.
  Eigen::MatrixXd applied_loads;
  std::vector<std::string> load_labels;
  std::vector<DistributionRun> distributions;  ///< per method of the options
  /// With force-length-velocity: frames x N_l, each path's F_max of the frame (N; a muscle's
  /// active capacity F_max fl fv cos(alpha), the constant F_max of the others); else empty.
  Eigen::MatrixXd max_force_N;
  std::optional<PlateAssignmentReport> plate_assignment;
  std::vector<Diagnostic> warnings;  ///< AnalysisInput::warnings
  int failedFrames() const;          ///< frames whose inverse dynamics status is not ok()
};

class Analysis;

/// The mutable data of frames analysed in sequence: the Simbody state (the last balanced
/// virtual-link pose is the next frame's warm start), the inverse dynamics, balance and
/// kinematics scratch, and the distributors' warm-start state. One per thread.
class AnalysisWorkspace {
 public:
  /// Throws std::invalid_argument if a distribution method cannot be built.
  explicit AnalysisWorkspace(const Analysis& analysis);
  /// Forgets the warm starts: virtual links back to their default pose, distributors cold.
  void reset();
  /// The state of the last frame (realized to Velocity after a good frame).
  const SimTK::State& state() const { return state_; }
  /// The wire kinematics of the last frame (computed when distribution methods are given).
  const StateWireKinematics& wireKinematics() const { return kin_; }

 private:
  friend class Analysis;
  const Analysis& analysis_;
  SimTK::State state_;
  InverseDynamics id_;
  VirtualLinkWorkspace vl_;
  StateWireKinematics kin_;
  std::vector<ForceDistributor> distributors_;
  Eigen::VectorXd q_links_, q_, tau_w_;  ///< warm start and scratch
  DistributionFrame frame_;
  GroundContactFrame contact_frame_;
  SparseMatrixRM J_all_;  ///< the wires' rows with the contact rows under them
  Eigen::VectorXd produced_, x_contact_;  ///< scratch: J^T T; the contact unknowns
};

/// The pipeline for one system. Immutable; every method is const and thread-safe given one
/// AnalysisWorkspace per thread.
class Analysis {
 public:
  /// Called after each frame of run() with the frame's result and the workspace (its state
  /// realized to Velocity after a good frame).
  using FrameCallback = std::function<void(const FrameResult&, const AnalysisWorkspace&)>;

  /// Builds the distribution problem (makeDistributionProblem with the settings, a_tau from
  /// the residual rule). Throws std::invalid_argument for an unsupported formulation/solver
  /// pair, out-of-range virtual-link options, or virtual links with mass.
  Analysis(const SomatoSystem& system, AnalysisOptions options = {});

  const SomatoSystem& system() const { return system_; }
  const AnalysisOptions& options() const { return options_; }
  /// The virtual-link balance of every frame (its scratch is in the AnalysisWorkspace).
  const VirtualLinkBalance& virtualLinks() const { return vl_; }
  /// The distribution problem every method solves (N_l paths, N_G DOFs).
  const DistributionProblem& problem() const { return problem_; }
  /// The residual rows of tau_G (options().residual_rows).
  const std::vector<int>& residualDofs() const { return residual_dofs_; }
  /// The distributed skeletal DOFs (every skeletal DOF not in residualDofs): where the
  /// physiological preset's reserve actuators act.
  const std::vector<int>& reserveDofs() const { return reserve_dofs_; }
  /// Per path (N_l): its failure load (N; failureLoadN; +inf for muscles) and whether it is
  /// passive tissue (held at its path-law tension by the physiological preset).
  const Eigen::VectorXd& failureLoads() const { return failure_N_; }
  const std::vector<bool>& passivePaths() const { return passive_; }
  /// The model's paths (wires, then cartilages): the first pathCount() unknowns of problem();
  /// with predicted ground contact the contact unknowns follow.
  int pathCount() const { return path_count_; }
  /// The ground contact (nullptr unless options().ground.predict).
  const GroundContact* groundContact() const { return contact_.get(); }
  /// Columns of DistributionRun::ground_reaction: per foot <foot>_fx, _fy, _fz (N),
  /// _copx, _copy, _copz (m), _tn (free moment, N m).
  const std::vector<std::string>& groundReactionLabels() const { return grf_labels_; }
  /// With PhysiologicalOptions::force_length_velocity: one entry per muscle whose capacity
  /// follows its fibre (path index, the unit's wires, the curve parameters used, whether the
  /// lengths were estimated); else empty.
  struct FiberMuscle {
    int path = -1;              ///< the muscle wire
    std::vector<int> unit;      ///< its musculotendon unit (musculotendonUnits)
    MuscleCurveParams params;   ///< with the muscle's l_opt, l_ts, alpha_0, v_max
    bool estimated = false;     ///< l_opt and l_ts estimated from the default pose
  };
  const std::vector<FiberMuscle>& fiberMuscles() const { return fiber_muscles_; }
  /// The per-frame F_max of every unknown (N) for the wires' lengths and lengthening speeds
  /// of a frame (N_l vectors as WireKinematicsData gives them): muscles with a fibre get
  /// F_max fl fv cos(alpha), the others problem().max_force_N.
  void frameMaxForces(const Eigen::VectorXd& length_m, const Eigen::VectorXd& speed_m_per_s,
                      Eigen::VectorXd& max_force_N) const;

  /// Step 1 of run(): reads the motion's pose table (`motion_path`, .sto/.mot) and the
  /// external loads of options().loads. Throws InputError naming the file(s) and every
  /// problem found (unknown columns or bodies, bad cut-off, loads outside the motion).
  AnalysisInput prepare(const std::string& motion_path) const;
  /// The same for a motion in memory: time_s (n, increasing; s) and coordinates
  /// (n x ncoord; rad, m); `label` names it in messages.
  AnalysisInput prepare(const Eigen::VectorXd& time_s, const Eigen::MatrixXd& coordinates,
                        const std::string& label) const;

  /// One frame (see the file comment) with the workspace's warm starts; writes `out`
  /// (resized on the first call). Throws std::invalid_argument only for wrong sizes of `in`;
  /// failures of the frame are in out.status.
  void analyzeFrame(AnalysisWorkspace& workspace, const FrameInput& in, FrameResult& out) const;

  /// Every frame of `input` in order with a fresh workspace; `per_frame` (optional) after each.
  AnalysisResult run(const AnalysisInput& input, const FrameCallback& per_frame = {}) const;
  /// prepare(motion_path) then run.
  AnalysisResult run(const std::string& motion_path, const FrameCallback& per_frame = {}) const;

 private:
  void buildProblem();
  void chooseFloor(AnalysisInput& input) const;
  void gatherLoads(AnalysisInput& input) const;
  void checkDistribution(const SparseMatrixRM& J, const Eigen::VectorXd& tau_G,
                         const Eigen::VectorXd& max_force,
                         DistributionResult& d, DistributionChecks& c,
                         Eigen::VectorXd& produced) const;  ///< produced: scratch, J^T T

  const SomatoSystem& system_;
  AnalysisOptions options_;
  VirtualLinkBalance vl_;
  DistributionProblem problem_;
  std::vector<int> residual_dofs_, reserve_dofs_;
  std::vector<PathForceParameters> laws_;  ///< every path's law (passive tensions T_s)
  std::vector<bool> passive_, muscle_;     ///< per path
  std::vector<FiberMuscle> fiber_muscles_;  ///< force-length-velocity muscles
  Eigen::VectorXd failure_N_;
  int path_count_ = 0;
  std::shared_ptr<const GroundContact> contact_;
  std::vector<std::string> grf_labels_;
  InverseDynamics loads_check_;  ///< for loadLink only (const, no scratch used)
};

}  // namespace somato
