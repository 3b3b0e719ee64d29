// somato/core/paths/wire_kinematics.h -- lengths, lengthening speeds and the length Jacobian of all
// wires and cartilages (docs/method.md section 3), on the geometry of one pose.
//
// Rows ("paths", N_l of them): Model::wires in order, then Model::cartilages in order.
// Columns: generalized speeds in topology order (N_G = Topology::ndof).
//
//   l_i   = sum_j |p_{i,j+1} - p_{i,j}|
//   J_i   = sum_j u_{i,j}^T (J_p{i,j+1} - J_p{i,j})    (u: unit segment directions)
//   ldot  = J u
//
// J is computed analytically: the point terms are gathered per link as a spatial force
// (g_k = u_{k-1} - u_k at point k) and carried from the links a path touches up to -- but not
// including -- their lowest common ancestor, where the net spatial force of a wire is exactly
// zero. Only the DOFs on that sub-tree are touched; the sparsity pattern is fixed at
// construction and no memory is allocated per pose.
//
// Pose-dependent paths (docs/wrapping.md): a conditional point is in the path only while its
// coordinate is in range; a moving point's coordinates in its body are functions of a
// coordinate, which adds u-direction-weighted R_GB e_k f_k'(q_c) on that coordinate's DOF;
// a wrap over a surface inserts two tangent points fixed on the surface's body, joined by a
// geodesic of the surface that contributes its length but nothing to J (envelope theorem:
// the tangent points minimise the length, so l's derivative is that of the path through them
// held fixed on the surface). Such a path's points vary per pose (WireKinematicsData::
// point_count); J's sparsity pattern is the union over all poses.
//
// The geometry (link poses, DOF screw axes) comes from a multibody engine: the plugin fills
// it from a realized Simbody state (somato/plugin/kinematics/kinematics.h).
#pragma once

#include <somato/core/model/model.h>
#include <somato/core/model/topology.h>
#include <somato/core/paths/wrapping.h>

#include <Eigen/SparseCore>
#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace somato {

using SparseMatrixRM = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;
struct WireKinematicsData;

/// Geometry of one pose of the tree, all in ground (G) frame.
/// Each DOF d moves the points of its link's subtree: a point Q moves with velocity
///   v_GQ = sum over DOFs d on the path from ground to Q's link of  v_d(Q) u[d],
///   v_d(Q) = w_d x (p_GQ - o_d) + v_d        (dofPointVelocity),
/// the twist (w_d, v_d) of DOF d at o_d = joint_origin_G_m[link of d], the origin of its
/// link's child joint frame M:
///   revolute (ball, pin, free rotations): w_d = dof_axis_G[d] (unit), v_d = 0;
///   prismatic (free translations):        w_d = 0, v_d = dof_axis_G[d] (unit);
///   custom joints (dof_screw):            w_d = dof_axis_G[d], v_d = dof_linear_G[d], both
///                                         from Simbody's H_FM columns, any length, either
///                                         may be zero (custom_joint.h).
/// All rotational DOFs of one mobilizer turn about its child joint frame's origin (true of
/// Simbody's Free, Ball and Pin mobilizers; a custom joint's twists are referred to it).
struct PoseGeometry {
  std::vector<Mat3> R_GL;              ///< per link, orientation of the link frame
  std::vector<Vec3> p_GL_m;            ///< per link, origin of the link frame (m)
  std::vector<Vec3> dof_axis_G;        ///< per DOF, the axis (w_d, or v_d if prismatic)
  std::vector<Vec3> joint_origin_G_m;  ///< per link, origin of its child joint frame M (m)
  std::vector<char> dof_prismatic;     ///< per DOF, 1 for translations (free joints)
  std::vector<char> dof_screw;         ///< per DOF, 1 for custom-joint DOFs
  std::vector<Vec3> dof_linear_G;      ///< per DOF, v_d (m/s per unit u) of custom DOFs, else 0
  std::vector<int> dof_link;           ///< per DOF, its link (Topology::dof_link)
  /// Pose coordinates (size Topology::ncoord; rad, m) that conditional and moving path points
  /// read: the 1-DOF coordinates (pin angles, custom joints' coordinates; q = the value).
  /// SomatoSystem::fillPoseGeometry leaves ball and free joints' entries 0.
  Eigen::VectorXd coordinate_values;

  void resize(const Topology& topology);
  /// Position in ground of a point fixed on a link (-1 = ground).
  Vec3 pointInGround(int link, const Vec3& p_L_m) const {
    return link < 0 ? p_L_m : Vec3(p_GL_m[link] + R_GL[link] * p_L_m);
  }
  /// w_d (rad/s per unit u_d; zero for prismatic DOFs).
  Vec3 dofAngular(int d) const { return dof_prismatic[d] ? Vec3::Zero() : dof_axis_G[d]; }
  /// v_d(Q): velocity (in G) of the point at p_G_m on DOF d's subtree per unit u_d.
  Vec3 dofPointVelocity(int d, const Vec3& p_G_m) const {
    if (dof_prismatic[d]) return dof_axis_G[d];
    const Vec3 v = dof_axis_G[d].cross(p_G_m - joint_origin_G_m[dof_link[d]]);
    return dof_screw[d] ? Vec3(v + dof_linear_G[d]) : v;
  }
};

/// Segment rule, the one every path computation uses (wire kinematics, the force element,
/// the statics, the virtual-link balance). For a segment d = p_{k+1} - p_k (m) and a contact
/// radius r >= 0 (m):
///   length     L(d) = |d|                    for |d| >= r
///                     r/2 + |d|^2 / (2 r)    for |d| < r   (C1 at |d| = r)
///   direction  u(d) = dL/dd = d / |d| (unit) for |d| >= r and d != 0, d / r below r,
///                     0 for d = 0 (r = 0: a zero-length segment has no direction)
/// (the branch is decided on |d| = sqrt(d . d) >= r).
/// r = 0 gives the exact length, used by every length that is reported or fed to a force
/// law; r = kSegmentContactRadius_m gives the virtual-link balance a length with a continuous
/// gradient when a link reaches a neighbouring point of its path (Newton's method). Where a
/// quantity divides by a segment's length (the lateral stiffness T / |d| of a path point,
/// the curvature T (I - u u^T) / |d|), max(|d|, kSegmentContactRadius_m) is used.
constexpr double kSegmentContactRadius_m = 1e-4;

/// The segment rule for one segment d (m) and contact radius r (m): returns L(d) (m), writes
/// u(d) and the distance |d| (m).
inline double segmentLength(const Vec3& d, double contact_radius_m, Vec3& u_G, double& distance_m) {
  const double n2 = d.squaredNorm();
  const double n = std::sqrt(n2);
  distance_m = n;
  if (n >= contact_radius_m && n > 0) {
    u_G = d / n;
    return n;
  }
  if (contact_radius_m > 0) {
    u_G = d / contact_radius_m;
    return 0.5 * contact_radius_m + 0.5 * n2 / contact_radius_m;
  }
  u_G.setZero();
  return 0.0;
}

/// Segments of one path of n >= 1 points at p_G_m[0..n) (m, in G), by the segment rule
/// with contact radius r (m): writes u_G[k] (dL/dd of the segment from point k to k+1) and
/// distance_m[k] (its |d|, m) for k < n-1, and 0 for k = n-1; returns the path length (m),
/// the sum of the segments' L.
double computePathSegments(const Vec3* p_G_m, int n, double contact_radius_m, Vec3* u_G,
                           double* distance_m);

/// dl/dp of point k of a path whose segment directions are u_G[0..n) (computePathSegments):
/// u_{k-1} - u_k, one term at either end. The wire pulls point k with -T dl/dp.
inline Vec3 lengthGradientAt(const Vec3* u_G, int n, int k) {
  Vec3 g = Vec3::Zero();
  if (k > 0) g += u_G[k - 1];
  if (k + 1 < n) g -= u_G[k];
  return g;
}

/// Lengthening speed (m/s) of a path from its segment directions u_G[0..n) and its points'
/// velocities v_G[0..n) (m/s, in G): sum_k u_k . (v_{k+1} - v_k).
double pathLengtheningSpeed(const Vec3* u_G, const Vec3* v_G_m_per_s, int n);

/// The path of every wire and cartilage, resolved against a topology: fixed via points, and
/// for wires conditional and moving points and wraps. Immutable after construction; share it
/// between threads.
class WirePaths {
 public:
  struct Point {
    int link = -1;  ///< -1 = ground
    Vec3 p_L_m = Vec3::Zero();  ///< AttachmentPoint::position_m (a moving point's fixed part)
  };

  /// Requires a validated model and its topology. Throws std::invalid_argument if a point
  /// names an unknown body, InputError (naming the wire) for an unknown or non-scalar
  /// coordinate of a conditional or moving point, an unknown wrap surface, an unsupported
  /// shape (torus), bad dimensions or quadrant, or a wrap range outside the path.
  WirePaths(const Model& model, const Topology& topology);

  int size() const { return static_cast<int>(names_.size()); }
  int ndof() const { return ndof_; }
  const std::vector<std::string>& names() const { return names_; }
  /// The model's points of path `path` (all of them, conditional ones included).
  const std::vector<Point>& points(int path) const { return points_[path]; }
  /// True if path `path`'s points depend on the pose (conditional or moving points, wraps):
  /// use WireKinematicsData::point_count, point_link and point_L_m for its current points.
  bool poseDependent(int path) const { return dynamic_[path] >= 0; }
  /// True if any path is pose-dependent.
  bool anyPoseDependent() const { return !dynamic_paths_.empty(); }
  /// Index of path `path`'s first point in the flat per-point arrays of WireKinematicsData
  /// (path i owns [pointOffset(i), pointOffset(i + 1)), room for its most points: its model
  /// points plus two per wrap; pointOffset(size()) = all points).
  int pointOffset(int path) const { return point_offset_[path]; }
  /// Moving-point terms of path `path`: [coordinateTermOffset(path),
  /// coordinateTermOffset(path + 1)) index WireKinematicsData::coordinate_term_dl_m.
  int coordinateTermOffset(int path) const { return term_offset_[path]; }
  /// The DOF (generalized speed index) of moving-point term t.
  int coordinateTermDof(int term) const { return term_dof_[term]; }
  /// The DOFs row `path` of J may touch (sorted), i.e. its sparsity pattern.
  std::vector<int> dofsOf(int path) const;
  /// Empty N_l x N_G matrix with J's sparsity pattern (values zero, compressed).
  const SparseMatrixRM& jacobianPattern() const { return pattern_; }

 private:
  friend struct WireKinematicsData;
  friend void computeWireLengths(const WirePaths&, const PoseGeometry&,
                                 Eigen::Ref<Eigen::VectorXd>);
  friend void computeWireKinematics(const WirePaths&, const PoseGeometry&, WireKinematicsData&);
  friend struct PathGatherer;
  struct PathLink {
    int link;         ///< link index
    int parent_slot;  ///< slot of the parent link in this path's list, -1 if the parent is
                      ///< the common ancestor (accumulation stops there)
    int dof_offset, dof_count;
    int value_offset;  ///< position of the link's first DOF among the row's stored values
  };
  struct PathPoint {
    int slot;  ///< slot of the point's link in the path's PathLink list, -1 if the point is
               ///< on the common ancestor (or ground) and so moves no DOF of this row
  };
  /// A pose-dependent path's model point: its condition and moving components.
  struct PointLaw {
    int condition_coordinate = -1;  ///< pose coordinate index, -1 = always in the path
    double condition_min = 0, condition_max = 0;
    std::array<int, 3> moving_coordinate{{-1, -1, -1}};  ///< pose coordinate per component
    std::array<int, 3> term{{-1, -1, -1}};  ///< moving-point term index per component
    std::array<ScalarFunction, 3> function;
  };
  struct Surface {
    std::string name;
    int link = -1;
    Mat3 R_LS = Mat3::Identity();
    Vec3 p_LS_m = Vec3::Zero();
    WrapShape shape;
  };
  struct PathWrap {
    int surface = 0;
    int begin = 0, end = 0;  ///< model point range, inclusive
    int slot = -1;           ///< slot of the surface's link (PathPoint::slot)
  };
  struct DynamicPath {
    std::vector<PointLaw> laws;   ///< per model point
    std::vector<PathWrap> wraps;  ///< in path order
    /// Values of the row whose columns only moving-point terms touch (zeroed per pose).
    std::vector<int> term_only_values;
  };
  /// Resolves a wire's conditions, moving points and wraps; returns its dynamic_paths_ index,
  /// or -1 if all its points are fixed.
  int addDynamicPath(const Model& model, const Topology& topology, const Wire& wire);
  int ndof_ = 0;
  std::vector<std::string> names_;
  std::vector<int> dynamic_;  ///< per path, index into dynamic_paths_ or -1 (fixed points)
  std::vector<DynamicPath> dynamic_paths_;
  std::vector<Surface> surfaces_;
  std::vector<int> term_offset_;  ///< N_l + 1
  std::vector<int> term_dof_;     ///< per moving-point term
  std::vector<int> term_value_;   ///< per term: index among its row's stored values
  std::vector<std::vector<Point>> points_;
  std::vector<int> point_offset_;             ///< N_l + 1
  std::vector<std::vector<PathLink>> links_;  ///< per path, deepest-first order
  std::vector<std::vector<PathPoint>> point_slot_;
  std::vector<std::vector<int>> slot_of_point_;  ///< PathPoint::slot per model point
  std::vector<char> dof_kind_;  ///< per DOF: 0 prismatic, 1 revolute, 2 screw (custom)
  SparseMatrixRM pattern_;
  int max_links_ = 0;
};

/// Results and scratch of the wire kinematics; allocate once per thread with the paths.
struct WireKinematicsData {
  explicit WireKinematicsData(const WirePaths& paths);
  Eigen::VectorXd length_m;  ///< N_l
  SparseMatrixRM J;          ///< N_l x N_G, dl/du (m per rad, m/m for translations)
  Eigen::VectorXd lengthening_speed_m_per_s;  ///< N_l, filled by computeLengtheningSpeeds
  /// Per point of all paths (flat, WirePaths::pointOffset), filled by computeWireKinematics:
  /// position in G (m), and of the segment to the next point of its path (0 at a path's last
  /// point) the unit direction and the length (m), by the segment rule with r = 0. A wrap's
  /// segment over its surface (between its two tangent points) has direction 0 and the
  /// geodesic's length.
  std::vector<Vec3> point_G_m, segment_u_G;
  std::vector<double> segment_length_m;
  /// Per path, the number of its points in this pose (path i's points are
  /// [pointOffset(i), pointOffset(i) + point_count[i])); fixed paths: all model points.
  std::vector<int> point_count;
  /// Per point: its link (-1 = ground; a tangent point: the surface's body) and its position
  /// in that link's frame (m), filled for pose-dependent paths (fixed paths: points()).
  std::vector<int> point_link;
  std::vector<Vec3> point_L_m;
  /// Per moving-point term (WirePaths::coordinateTermOffset): its part of dl/du on the
  /// coordinate's DOF, g . R_GB e_k f_k'(q) (m per rad or m/m; 0 while the point is out of
  /// the path). The force element applies -T times it as a generalized force.
  std::vector<double> coordinate_term_dl_m;
  // scratch
  std::vector<Vec3> force_, moment_;
  std::vector<int> slot_;
  std::vector<int> key_;
  std::vector<char> surf_;
};

/// Lengths only (cheapest). lengths_m: size N_l.
void computeWireLengths(const WirePaths& paths, const PoseGeometry& pose,
                        Eigen::Ref<Eigen::VectorXd> lengths_m);

/// Lengths and the Jacobian into data.length_m and data.J, the points' positions and the
/// segments into data.point_G_m, data.segment_u_G and data.segment_length_m.
void computeWireKinematics(const WirePaths& paths, const PoseGeometry& pose,
                           WireKinematicsData& data);

/// data.lengthening_speed_m_per_s = data.J * u; requires computeWireKinematics first.
/// u: generalized speeds (size N_G; rad/s and m/s).
void computeLengtheningSpeeds(const Eigen::Ref<const Eigen::VectorXd>& u, WireKinematicsData& data);

}  // namespace somato
