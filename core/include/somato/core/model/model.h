// somato/core/model/model.h -- the in-memory description of a musculoskeletal model.
//
// Notation (Drake/Simbody style): p_BQ is the position of point Q measured from the origin of
// frame B and expressed in B; X_PF is the pose of frame F in frame P. All quantities are SI:
// metres, kilograms, seconds, newtons, radians. Rotations are stored as rotation vectors
// (axis * angle, radians), the same parametrisation the pose files use.
//
// A Model is plain data: it is what a model file says, nothing derived. It is read-only for
// the algorithms (see topology.h for the derived multibody layout). Loading (model_xml.h)
// guarantees the consistency rules listed in docs/model-format.md.
#pragma once

#include <somato/core/math/function.h>  // ScalarFunction: custom joints, moving path points
#include <somato/core/math/so3.h>  // rotation vectors: rotationFromVector, vectorFromRotation

#include <Eigen/Core>
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace somato {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Where an element was read from (empty file / line 0 for elements made in code).
struct SourceLocation {
  std::string file;
  int line = 0;
};

/// The pose of a frame F in a body frame B: origin p_BF (m) and orientation as a rotation
/// vector r_BF (rad). R_BF = exp([r_BF]x).
struct FramePose {
  Vec3 position_m = Vec3::Zero();
  Vec3 rotation_rad = Vec3::Zero();
};

/// Simple display geometry attached to a body (for pictures; no dynamics).
struct Geometry {
  enum class Shape { Sphere, Capsule, Cylinder, Box, Ellipsoid };
  Shape shape = Shape::Sphere;
  /// Sphere: (radius). Capsule, Cylinder: (radius, half-length along the local Y axis).
  /// Box: half-extents (x, y, z). Ellipsoid: semi-axes (x, y, z). Metres; unused entries 0.
  Vec3 size_m = Vec3::Zero();
  FramePose pose;  ///< pose of the shape's frame in the body frame
};

/// A rigid link (one or several anatomical bones moving as one).
struct Body {
  std::string name;
  double mass_kg = 0;
  Vec3 com_B_m = Vec3::Zero();                 ///< centre of mass, in the body frame
  Mat3 inertia_com_B_kgm2 = Mat3::Identity();  ///< inertia about the COM, body axes (symmetric)
  std::vector<std::string> bones;              ///< anatomical bones this link groups
  std::string region;                          ///< optional grouping, e.g. "spine", "arm_r"
  std::vector<Geometry> geometry;
  SourceLocation where;
};

enum class JointType { Free, Ball, Pin, Weld, Custom };

/// Range of one pose coordinate of a joint (name as in pose files: rx, ry, rz, px, py, pz,
/// angle). Radians for rotations, metres for translations.
struct CoordinateRange {
  std::string coordinate;
  double min = 0;
  double max = 0;
};

/// A generalized coordinate of a custom joint (OpenSim's Coordinate). Its name is unique in
/// the model and is at once the DOF name, the pose coordinate name and the pose-file column
/// (so OpenSim .mot/.sto files load as they are). Radians for rotational coordinates, metres
/// for translational ones. A custom joint's generalized speed is the coordinate's rate
/// (q = the coordinate, u = dq/dt).
struct JointCoordinate {
  std::string name;
  bool rotational = true;  ///< rad (true) or m (false)
  double default_value = 0;
  double min = -std::numeric_limits<double>::infinity();  ///< range (rad or m)
  double max = std::numeric_limits<double>::infinity();
  bool clamped = false;  ///< inverse kinematics keeps the coordinate in [min, max]
  SourceLocation where;
};

/// One of the six axes of a custom joint's spatial transform (OpenSim's TransformAxis):
/// a rotation about, or a translation along, the unit `axis` by function(coordinate) (rad
/// or m). An axis without a coordinate is fixed at the function's constant value.
struct TransformAxis {
  Vec3 axis = Vec3::UnitX();
  std::string coordinate;  ///< a JointCoordinate of the same joint, or empty
  ScalarFunction function = ScalarFunction::constant(0);
};

/// A joint between a parent body (or "ground") and a child body. The joint moves the child's
/// joint frame M relative to the parent's joint frame F; at the zero pose F and M coincide.
///   free: 6 DOF (rotation vector r_FM and position p_FM, both expressed in F)
///   ball: 3 DOF (rotation vector r_FM in F)
///   pin : 1 DOF (rotation by `angle` about `axis`, the axis given in F (equal to it in M))
///   weld: 0 DOF
///   custom: one DOF per coordinate (OpenSim's CustomJoint, Simbody's FunctionBased
///           mobilizer): R_FM = Rot(a_1, f_1) Rot(a_2, f_2) Rot(a_3, f_3) for the three
///           rotation axes (each about its axis as already turned by the previous rotations,
///           axes given in F), then p_FM = sum_k f_k t_k for the three translation axes t_k
///           (in F); f_k = the axis's function of its coordinate
struct Joint {
  std::string name;
  JointType type = JointType::Ball;
  std::string parent;                        ///< a body name or "ground"
  std::string child;                         ///< a body name
  FramePose parent_frame;                    ///< X_PF: joint frame F in the parent body's frame
  FramePose child_frame;                     ///< X_CM: joint frame M in the child body's frame
  Vec3 axis = Vec3::UnitZ();                 ///< pin only: unit rotation axis in F
  Vec3 default_rotation_rad = Vec3::Zero();  ///< free, ball: default r_FM
  Vec3 default_position_m = Vec3::Zero();    ///< free: default p_FM
  double default_angle_rad = 0;              ///< pin: default angle
  std::vector<CoordinateRange> ranges;       ///< optional
  /// custom only: the coordinates (DOF order) and the six transform axes
  std::vector<JointCoordinate> coordinates;
  std::array<TransformAxis, 3> rotations;
  std::array<TransformAxis, 3> translations;
  SourceLocation where;
};

/// One angle's fixed range in an anatomical joint limit (JointLimit). Radians; an absent
/// bound is -inf / +inf.
struct JointAngleRange {
  int angle = 0;     ///< which angle of the sequence: 0, 1, 2 (q1, q2, q3)
  std::string name;  ///< optional label, e.g. "flexion", "axial_rotation"
  double min_rad = -std::numeric_limits<double>::infinity();
  double max_rad = std::numeric_limits<double>::infinity();
};

/// The range of one angle as a piecewise-linear function of another angle of the same
/// sequence (e.g. knee axial rotation against flexion), constant beyond the first and last
/// knots. Radians.
struct JointAngleCoupling {
  int angle = 2;                ///< the limited angle (0, 1, 2)
  int by = 0;                   ///< the angle its range depends on (0, 1, 2; != angle)
  std::vector<double> by_rad;   ///< knots, strictly increasing (>= 1)
  std::vector<double> min_rad;  ///< range at each knot, min <= max
  std::vector<double> max_rad;
};

/// An anatomical limit of a ball joint's rotation, in joint angles: an optional element,
/// separate from the box `ranges` on rotation-vector components, which stay for sampling and
/// inverse kinematics (docs/model-format.md, "Joint limits"). The rotation R_FM is written as
/// three rotations about the unit axes a_k in `sequence`, body-fixed (intrinsic, each about
/// the axis as already turned by the previous ones):
///     R_FM = Rot(a1, q1) Rot(a2, q2) Rot(a3, q3)
/// "ZXY" is Grood & Suntay's joint coordinate system in human53's axes (flexion about the
/// proximal Z, ab/adduction about the floating X, axial rotation about the distal Y); the
/// first and last axes equal (e.g. "YXY", ISB's shoulder) make an Euler sequence. Angles:
/// q1, q3 in (-pi, pi], q2 in [-pi/2, pi/2] (Cardan) or [0, pi] (Euler).
struct JointLimit {
  std::string joint;                          ///< a ball joint, at most one limit per joint
  std::string sequence = "ZXY";               ///< three of X, Y, Z; consecutive axes differ
  std::vector<JointAngleRange> ranges;        ///< fixed ranges (at most one per angle)
  std::vector<JointAngleCoupling> couplings;  ///< coupled ranges (apply with the fixed ones)
  std::string source;                         ///< where the numbers come from (free text)
  SourceLocation where;
};

/// A massless 6-DOF body where wires meet (furcations, ring composites). It is connected to
/// its parent (a body or "ground") by an implicit free joint of the same name whose parent
/// joint frame is the parent's body frame and whose child joint frame is the link's frame.
struct VirtualLink {
  std::string name;
  std::string parent = "ground";
  FramePose default_pose;  ///< default pose of the link's frame in the parent's body frame
  SourceLocation where;
};

enum class WireKind { Muscle, Tendon, Ligament };

/// A path point whose position in its body is a function of coordinates (OpenSim's
/// MovingPathPoint): component k of p_BQ is function[k](coordinate[k]) (m); a component
/// without a coordinate keeps AttachmentPoint::position_m's value.
struct MovingPoint {
  std::array<std::string, 3> coordinate;  ///< a 1-DOF coordinate (custom joint coordinate
                                          ///< or pin joint "<joint>.angle"), or empty
  std::array<ScalarFunction, 3> function;
};

/// A point fixed in a body's (or virtual link's, or ground's) frame.
struct AttachmentPoint {
  AttachmentPoint() = default;
  AttachmentPoint(std::string body_name, const Vec3& p_BQ_m)
      : body(std::move(body_name)), position_m(p_BQ_m) {}
  std::string body;                ///< body, virtual link or "ground"
  Vec3 position_m = Vec3::Zero();  ///< p_BQ, in the body's frame
  /// OpenSim's ConditionalPathPoint: the point belongs to the path only while this
  /// coordinate is within [condition_min, condition_max] (rad or m). Empty: always.
  std::string condition_coordinate;
  double condition_min = -std::numeric_limits<double>::infinity();
  double condition_max = std::numeric_limits<double>::infinity();
  std::optional<MovingPoint> moving;  ///< OpenSim's MovingPathPoint, or empty (fixed)
};

/// A smooth obstacle fixed on a body that wires wrap over (OpenSim's WrapObject). The wire
/// takes the shortest path over the surface between its neighbouring points when the straight
/// segment would pass through it. Surface frame S: pose in the body frame; the cylinder's and
/// the torus's axis is S's Z axis (OpenSim's convention), the shapes are centred at S's origin.
struct WrapSurface {
  enum class Shape { Cylinder, Sphere, Ellipsoid, Torus };
  std::string name;
  std::string body;  ///< body or "ground"
  Shape shape = Shape::Cylinder;
  FramePose pose;  ///< X_BS
  /// Sphere (radius); cylinder (radius, length along Z); ellipsoid (semi-axes x, y, z);
  /// torus (inner radius = tube radius, outer radius = distance of the tube centre). Metres.
  Vec3 dimensions_m = Vec3::Zero();
  /// OpenSim's quadrant: the side the wire may wrap on ("all", "+x", "-x", "+y", "-y", "+z",
  /// "-z", in S).
  std::string quadrant = "all";
  SourceLocation where;
};

/// A wire's wrap over a surface (OpenSim's PathWrap), applied to the segments between path
/// points range_begin and range_end (0-based, inclusive; -1 = the path's first / last point).
struct WireWrap {
  std::string surface;  ///< a WrapSurface name
  int range_begin = -1;
  int range_end = -1;
};

/// A wire: origin, frictionless via-points, end. Tension is uniform and only pulls.
/// Parameters a file leaves out are empty (std::nullopt): the model's per-kind defaults or
/// the algorithm's documented default apply.
struct Wire {
  std::string name;
  WireKind kind = WireKind::Muscle;
  std::vector<AttachmentPoint> points;   ///< >= 2, ordered origin .. end
  std::optional<double> slack_length_m;  ///< empty: length at the default pose
  std::optional<double> stiffness_N_per_m;
  std::optional<double> damping_Ns_per_m;
  std::optional<double> max_isometric_force_N;  ///< muscles
  /// Muscles, Hill-type parameters for the active force-length-velocity scaling
  /// (core/paths/muscle_curves.h); any may be empty (the user of the curves says what then).
  std::optional<double> optimal_fiber_length_m;  ///< l_opt: fibre length of peak active force
  /// Rigid-tendon slack length of the musculotendon unit (m): fibre length along the tendon =
  /// unit length - this.
  std::optional<double> tendon_slack_length_m;
  std::optional<double> pennation_angle_rad;  ///< alpha_0 at l_opt, in [0, pi/2)
  /// v_max in optimal fibre lengths per second (> 0; Thelen 2003's default is 10).
  std::optional<double> max_contraction_velocity_per_s;
  /// Tension at which the tissue fails (N, > 0); empty: the kind default (failure_load.h).
  std::optional<double> failure_load_N;
  std::string muscle;  ///< tendons: name of the muscle wire it is coupled to (may be empty)
  std::vector<WireWrap> wraps;  ///< surfaces the wire wraps over, in path order
  SourceLocation where;
};

/// A cartilage: a linear spring-damper between two points; pushes and pulls.
struct Cartilage {
  std::string name;
  AttachmentPoint a, b;
  double stiffness_N_per_m = 0;
  std::optional<double> rest_length_m;  ///< empty: distance at the default pose
  double damping_Ns_per_m = 0;
  double contact_area_m2 = 0;
  /// Compressive force at which the joint fails (N, magnitude, > 0); empty: the cartilage
  /// kind default (failure_load.h).
  std::optional<double> failure_load_N;
  SourceLocation where;
};

/// A motion-capture marker fixed on a body.
struct Marker {
  std::string name;
  std::string body;
  Vec3 position_m = Vec3::Zero();
  double weight = 1;  ///< relative weight in inverse kinematics (>= 0)
  SourceLocation where;
};

/// A point of a body that may touch the floor (ground-reaction prediction without force
/// plates, plugin/contact/ground_contact.h): e.g. the heel or a metatarsal head, on the sole.
struct ContactPoint {
  std::string name;
  std::string body;                ///< a body (not a virtual link, not ground)
  Vec3 position_m = Vec3::Zero();  ///< p_BP, in the body's frame
  SourceLocation where;
};

/// A body welded to ground in simulations of this model (boundary condition; e.g. the head in
/// the paper's gravity-drop test). Kinematics ignores it.
struct FixedBody {
  std::string body;
  SourceLocation where;
};

/// Per-kind default parameters (model-wide); any may be empty.
struct KindDefaults {
  std::optional<double> stiffness_N_per_m;
  std::optional<double> damping_Ns_per_m;
  std::optional<double> failure_load_N;  ///< N, > 0 (failure_load.h)
};

/// The whole model. Element order is meaningful: wire rows of J follow `wires` then
/// `cartilages`; DOF order follows topology.h.
struct Model {
  static constexpr int kFormatVersion = 1;
  int format_version = kFormatVersion;
  std::string name;
  std::string description;
  Vec3 gravity_m_per_s2{0, -9.80665, 0};  ///< in ground; ISB frames: Y is superior
  std::vector<Body> bodies;
  std::vector<Joint> joints;
  std::vector<VirtualLink> virtual_links;
  std::vector<Wire> wires;
  std::vector<Cartilage> cartilages;
  std::vector<Marker> markers;
  std::vector<FixedBody> fixed_bodies;
  std::vector<JointLimit> joint_limits;  ///< optional anatomical limits (ball joints)
  std::vector<ContactPoint> contact_points;  ///< optional floor contact points
  std::vector<WrapSurface> wrap_surfaces;    ///< optional wrapping obstacles
  KindDefaults muscle_defaults, tendon_defaults, ligament_defaults, cartilage_defaults;
  std::string source_file;  ///< file it was loaded from (empty if built in code)

  /// Index lookups (linear scans; for set-up code, not per-frame loops). -1 if absent.
  int findBody(const std::string& name) const;
  int findJoint(const std::string& name) const;
  int findVirtualLink(const std::string& name) const;
  int findWire(const std::string& name) const;
  int findCartilage(const std::string& name) const;
  int findMarker(const std::string& name) const;
  int findJointLimit(const std::string& joint) const;  ///< by joint name
  int findContactPoint(const std::string& name) const;
  int findWrapSurface(const std::string& name) const;
};

const char* toString(JointType);
const char* toString(WireKind);
const char* toString(Geometry::Shape);
const char* toString(WrapSurface::Shape);

/// Number of degrees of freedom (generalized speeds) of a joint type: 6, 3, 1, 0; for
/// custom joints the number depends on the joint: use dofCount(const Joint&).
int dofCount(JointType);
/// Number of degrees of freedom of a joint (custom: its coordinates).
int dofCount(const Joint&);

}  // namespace somato
