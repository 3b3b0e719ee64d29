// somato/plugin/analysis/outputs.h -- the somatosensory outputs of one analysed frame
// (docs/method.md section 6; every file and column in docs/outputs.md): muscles and
// musculotendon units, tendons and ligaments, cartilages, joint reactions and bone-section
// stresses, from the frame's balanced pose, its accelerations, the distribution's tensions and
// the external loads.
//
// Notation (SI: m, m/s, N, N m, Pa; vectors in ground G unless a frame is named):
//   T_i        tension of path i (N; positive pulls, a cartilage pushes with T < 0)
//   l_MT       musculotendon length (core/model/musculotendon.h): the muscle wire and its
//              coupled tendons, at the balanced virtual-link pose; dl_MT/dt = J u
//   l_T(T)     the unit's tendon length at tension T: with the muscle's tendon_slack_length
//              l_ts and max_isometric_force F_max, l_ts (1 + eps(T / F_max)) with Thelen 2003's
//              tendon strain curve (thelenTendonStrain); else, for a unit with tendon wires, the
//              sum over them of slack + the stretch of their spring law at their own tension;
//              else the rigid tendon slack of the analysis's estimate (unit at the default pose
//              minus l_opt)
//   fibre      along the tendon x = l_MT - l_T(T); with constant-thickness pennation
//              l_f = sqrt(x^2 + (l_opt sin alpha_0)^2) (muscleFiberState); its speed
//              cos(alpha) (dl_MT/dt - dl_T/dt), dl_T/dt the backward difference of l_T over the
//              previous frame of the same workspace (0 on a workspace's first frame)
//   strain     of a tendon or ligament: l / l_slack - 1 (l_slack of its resolved path law)
//   joint reaction of joint j (parent P, child C): the wrench the parent exerts on the child
//              across the joint, at the origin of the child joint frame M, = the sum over
//              the child's subtree (bodies and virtual links) of its inertial wrench
//              (m a_com, dH/dt) minus its applied loads (gravity, every wire and cartilage
//              point force on the subtree, external loads): what the joint's constraint and
//              its reserve actuator carry, the tissues modelled as paths excluded
//   bone section on body B: the plane through c (B frame) with unit normal n (distal); the
//              internal load is the wrench the distal part exerts on the proximal part at c:
//              R = -(sum over the distal part of B and the subtrees of B's distal child joints
//              of inertial minus applied), in the section frame (e1, e2, n); a virtual link on
//              B counts on the side where its origin is in the frame
//
// Model and data: SomatosensoryOutputs is built once from an Analysis and is immutable; a frame's
// scratch and the previous tendon lengths live in an OutputsWorkspace, its values in an
// OutputsFrame (one row per quantity group). Per frame nothing is allocated.
//
// Example (in an Analysis frame callback, after analyzeFrame):
//   const SomatosensoryOutputs outputs(analysis);
//   OutputsWorkspace ws(outputs);
//   OutputsFrame row(outputs);
//   outputs.compute(analysis_ws, result, 0, udot, ws, row);   // method 0's tensions
//   row.values[static_cast<int>(OutputGroup::JointReactions)]  // 12 per joint
#pragma once

#include <somato/core/paths/muscle_curves.h>
#include <somato/plugin/analysis/analysis.h>

#include <Eigen/Core>

#include <string>
#include <vector>

namespace somato {

/// Thelen 2003's tendon strain (dimensionless) at normalised tension f = T / F_max (the inverse
/// of OpenSim's Thelen2003Muscle tendon force-length curve): with eps_0 = strain at F_max,
/// eps_toe = 0.609 eps_0, k_toe = 3, F_toe = 0.33, k_lin = 1.712 / eps_0,
///   f <= F_toe:  eps = eps_toe / k_toe ln(1 + f (e^k_toe - 1) / F_toe)
///   f >  F_toe:  eps = eps_toe + (f - F_toe) / k_lin;   0 for f <= 0.
double thelenTendonStrain(double force_fraction, double strain_at_max_force = 0.04);

/// Area properties of a hollow elliptical section: outer semi-axes a (along e1) and b (along
/// e2), wall (cortical) thickness t < min(a, b), inner semi-axes a - t, b - t. SI.
struct SectionProperties {
  double a_m = 0, b_m = 0, thickness_m = 0;
  double area_m2 = 0;      ///< pi (a b - a_i b_i)
  double I1_m4 = 0;        ///< second moment about e1: integral of y^2 = pi/4 (a b^3 - a_i b_i^3)
  double I2_m4 = 0;        ///< about e2: integral of x^2 = pi/4 (a^3 b - a_i^3 b_i)
  double enclosed_m2 = 0;  ///< area inside the wall's mid-line pi (a - t/2)(b - t/2) (Bredt)
};
/// Throws std::invalid_argument unless 0 < t < min(a, b).
SectionProperties hollowEllipse(double a_m, double b_m, double thickness_m);

/// Stresses of a section loaded by force F = (V1, V2, N) and moment M = (M1, M2, M_t) in the
/// section frame (e1, e2, n), the load the distal part exerts on the proximal part (N > 0
/// tension). Pa.
struct SectionStress {
  double axial_Pa = 0;  ///< N / A (tension positive)
  /// Largest |M1 y / I1 - M2 x / I2| on the outer ellipse:
  /// sqrt((M1 b / I1)^2 + (M2 a / I2)^2).
  double bending_Pa = 0;
  double shear_Pa = 0;    ///< thin-walled tube estimate 2 |V| / A (exact for a thin circle)
  double torsion_Pa = 0;  ///< Bredt: |M_t| / (2 A_m t)
  /// Upper bound of the von Mises stress: sqrt((|axial| + bending)^2 + 3 (shear + torsion)^2)
  /// (the peaks combined as if at one point).
  double von_mises_Pa = 0;
};
SectionStress sectionStress(const SectionProperties& p, const Vec3& force_S_N,
                            const Vec3& moment_S_Nm);

/// A bone section: a plane of a body, with its hollow-ellipse geometry.
struct BoneSectionSpec {
  std::string name;                                     ///< column prefix, e.g. "femur_r_mid"
  std::string body;                                     ///< a body of the model
  Vec3 center_B_m = Vec3::Zero();                       ///< c, in the body frame
  Vec3 normal_B = Vec3::UnitY();                        ///< n (unit), pointing to the distal part
  Vec3 axis1_B = Vec3::UnitX();                         ///< e1 (unit, normal to n): the semi-axis a
  double outer_a_m = 0, outer_b_m = 0, cortical_m = 0;  ///< hollowEllipse's a, b, t
  std::string source;                                   ///< where the geometry comes from
};

/// The default mid-shaft sections of a model's long bones: every body named femur*, tibia*,
/// fibula*, humerus*, radius*, ulna* (any case). The shaft axis runs from the body's
/// parent-joint centre (its child joint frame origin) to the point of the body farthest from it
/// among its child joints' centres and its path points; c is its midpoint, n its direction,
/// e1 the body's X axis (anterior in ISB frames) made normal to n, e2 = n x e1. Section sizes:
/// the table in docs/outputs.md ("Bone sections").
std::vector<BoneSectionSpec> defaultBoneSections(const Model& model, const Topology& topology);

/// The quantity groups, one output file each (OutputsFrame::values, SomatosensoryOutputs::
/// labels and fileStem).
enum class OutputGroup {
  MuscleLengths,           ///< l_MT per unit (m)
  MuscleSpeeds,            ///< dl_MT/dt per unit (m/s)
  FiberLengths,            ///< l_f per unit (m)
  FiberLengthsNormalized,  ///< l_f / l_opt per unit
  FiberSpeeds,             ///< dl_f/dt per unit (m/s)
  MuscleForceFraction,     ///< T / F_max per unit (the muscle wire's constant F_max)
  Strain,                  ///< l / l_slack - 1 per tendon and ligament
  FailureFraction,         ///< T / failure load per tendon and ligament
  Cartilage,               ///< per cartilage <name>_force_N (compression > 0), then per
                           ///< cartilage <name>_pressure_Pa (force / contact area)
  JointReactions,          ///< per joint 12: <joint>_fx/fy/fz/mx/my/mz_child, ..._parent
  /// per joint 4: the force across the joint on the child, the reaction plus the cartilages
  /// between parent and child (their force on the child's points), in the child's frame
  /// (<joint>_contact_fx/fy/fz_child, N) and its magnitude (<joint>_contact_N)
  JointContact,
  BoneStress,  ///< per section 11 (docs/outputs.md)
  Count
};
constexpr int kOutputGroupCount = static_cast<int>(OutputGroup::Count);

class SomatosensoryOutputs;

/// One frame's outputs: one row per group (sizes fixed at construction).
struct OutputsFrame {
  explicit OutputsFrame(const SomatosensoryOutputs& outputs);
  std::vector<Eigen::VectorXd> values;  ///< kOutputGroupCount rows
  Eigen::VectorXd& row(OutputGroup g) { return values[static_cast<int>(g)]; }
  const Eigen::VectorXd& row(OutputGroup g) const { return values[static_cast<int>(g)]; }
};

/// Scratch and history of frames computed in sequence (one per thread or stream).
class OutputsWorkspace {
 public:
  explicit OutputsWorkspace(const SomatosensoryOutputs& outputs);
  /// Forgets the previous frame (the next frame's tendon speeds are 0).
  void reset();

 private:
  friend class SomatosensoryOutputs;
  Eigen::VectorXd udot_;  ///< udot with the virtual-link entries zeroed
  /// Per link, in G: angular velocity; the J udot part of the angular acceleration and of the
  /// acceleration of the link frame's origin; the totals (J udot + Jdot u).
  std::vector<Vec3> omega_, alpha_, a_origin_, alpha_total_, a_total_;
  /// Per link: inertial minus applied over its subtree, about G's origin (N, N m), and its own
  /// inertial minus gravity part; per path point the force its path puts on it (N).
  std::vector<Vec3> force_, moment_, inertial_force_, inertial_moment_, point_force_;
  std::vector<ExternalLoad> loads_;  ///< the frame's loads and predicted contact forces
  Eigen::VectorXd tendon_prev_m_;    ///< per unit: l_T of the previous frame
  double time_prev_s_ = 0;
  bool has_prev_ = false;
};

/// The outputs of an Analysis's frames. Immutable; const methods thread-safe given one
/// workspace per thread.
class SomatosensoryOutputs {
 public:
  /// Sections: empty = defaultBoneSections. Throws std::invalid_argument naming the section
  /// for an unknown body or a bad geometry.
  explicit SomatosensoryOutputs(const Analysis& analysis,
                                std::vector<BoneSectionSpec> sections = {});

  const Analysis& analysis() const { return analysis_; }
  /// Column labels of a group (docs/outputs.md).
  const std::vector<std::string>& labels(OutputGroup g) const {
    return labels_[static_cast<int>(g)];
  }
  /// The file name stem of a group ("muscle_lengths", ...).
  static const char* fileStem(OutputGroup g);
  /// One line naming the group's quantity and units (file headers).
  static const char* title(OutputGroup g);
  const std::vector<BoneSectionSpec>& sections() const { return sections_; }
  /// Per section: its area properties.
  const std::vector<SectionProperties>& sectionProperties() const { return props_; }
  /// Per musculotendon unit: the muscle's curve parameters (l_opt, l_ts, alpha_0) and whether
  /// l_opt and l_ts were estimated from the default pose.
  const std::vector<MuscleCurveParams>& unitParams() const { return unit_params_; }
  const std::vector<bool>& unitEstimated() const { return unit_estimated_; }
  /// The model joints of the joint-reaction columns, in Model::joints order, with their child
  /// links.
  const std::vector<int>& reactionJoints() const { return joints_; }

  /// One frame from its state (realized to Velocity, virtual links balanced), its wire
  /// kinematics at that state (lengths, point positions and segments, lengthening speeds),
  /// the tensions (at least pathCount() entries, N), the accelerations udot (ndof; virtual-link
  /// entries ignored) and the external loads in ground. Writes every row of `out`. Throws
  /// std::invalid_argument on wrong sizes only.
  void compute(const SimTK::State& state, const WireKinematicsData& kin,
               const Eigen::Ref<const Eigen::VectorXd>& tension_N,
               const Eigen::Ref<const Eigen::VectorXd>& udot,
               const std::vector<ExternalLoad>& loads, OutputsWorkspace& ws,
               OutputsFrame& out) const;
  /// The same after Analysis::analyzeFrame: the workspace's state and wire kinematics, method
  /// `method`'s tensions, the frame's applied loads and, with predicted ground contact, the
  /// method's contact-point forces. A frame whose method did not solve gets NaN rows.
  void compute(const AnalysisWorkspace& analysis_ws, const FrameResult& frame, int method,
               const Eigen::Ref<const Eigen::VectorXd>& udot, OutputsWorkspace& ws,
               OutputsFrame& out) const;

 private:
  friend class OutputsWorkspace;
  struct Unit {
    int muscle = -1;
    std::vector<int> tendons;  ///< tendon wires of the unit
    std::vector<int> wires;    ///< all wires of the unit
    bool thelen = false;       ///< l_T from tendon_slack_length and Thelen's curve
    double max_force_N = 0;
  };
  struct SectionData {
    int link = -1;
    std::vector<int> points;    ///< flat path-point indices on the body, distal side
    std::vector<int> children;  ///< child bodies whose joint lies on the distal side
    std::vector<int> links;     ///< virtual links on the body (side decided per frame)
    bool com_distal = false;
  };
  void bodyLoads(const SimTK::State& state, const WireKinematicsData& kin,
                 const Eigen::Ref<const Eigen::VectorXd>& tension_N,
                 const std::vector<ExternalLoad>& loads, OutputsWorkspace& ws) const;

  const Analysis& analysis_;
  std::vector<std::vector<std::string>> labels_;
  std::vector<Unit> units_;
  std::vector<MuscleCurveParams> unit_params_;
  std::vector<bool> unit_estimated_;
  std::vector<int> passive_wires_;  ///< tendons and ligaments
  std::vector<PathForceParameters> laws_;
  std::vector<int> cartilage_area_;  ///< cartilages with a contact area (validated models: all)
  std::vector<int> joints_, joint_link_;
  std::vector<std::vector<int>> joint_cartilage_points_;  ///< per joint: child-side points
  std::vector<BoneSectionSpec> sections_;
  std::vector<SectionProperties> props_;
  std::vector<SectionData> section_data_;
  std::vector<int> path_offset_;  ///< WirePaths::pointOffset, N_l + 1
  std::vector<int> point_link_;   ///< per flat path point: its link (-1 ground)
  std::vector<int> contact_link_;
  std::vector<Vec3> contact_p_L_m_;  ///< predicted contact points (GroundContact order)
};

class JsonWriter;

/// Writes one method's summary object of summary.json (docs/outputs.md, "summary.json") into
/// `w`: frames solved; per output quantity (muscle tensions, each group's columns of one unit)
/// the mean |value| and the peak |value| (signed value, column, frame, time) with the five
/// largest columns; the joint contact peaks in body weights; the reserves' worst DOFs (RMS and
/// peak) and the root residuals. `groups[g]`: frames x labels(g) of OutputGroup g over the run
/// (NaN rows where not computed); only frames whose method solved count. A number without any
/// finite value (no frame solved) is null.
void writeOutputsSummary(JsonWriter& w, const SomatosensoryOutputs& outputs,
                         const AnalysisResult& result, int method,
                         const std::vector<Eigen::MatrixXd>& groups);

}  // namespace somato
