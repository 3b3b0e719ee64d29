// somato/core/paths/wire_kinematics.h -- lengths, lengthening speeds and the length Jacobian of all
// wires and cartilages (method.md section 3), on the geometry of one pose.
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
// The geometry (link poses, DOF screw axes) comes from a multibody engine: the plugin fills
// it from a realized Simbody state (somato/plugin/kinematics/kinematics.h).
#pragma once

#include <somato/core/model/model.h>
#include <somato/core/model/topology.h>

#include <Eigen/SparseCore>
#include <string>
#include <vector>

namespace somato {

using SparseMatrixRM = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;
struct WireKinematicsData;

/// Geometry of one pose of the tree, all in ground (G) frame.
/// The velocity of a point Q fixed on link L is v_GQ = sum over DOFs d on the path from
/// ground to L of  (revolute)  dof_axis_G[d] x (p_GQ - joint_origin_G[link of d]) * u[d]
///                 (prismatic) dof_axis_G[d] * u[d].
/// All rotational DOFs of one mobilizer turn about its child joint frame's origin (true of
/// Simbody's Free, Ball and Pin mobilizers).
struct PoseGeometry {
  std::vector<Mat3> R_GL;          ///< per link, orientation of the link frame
  std::vector<Vec3> p_GL_m;        ///< per link, origin of the link frame (m)
  std::vector<Vec3> dof_axis_G;    ///< per DOF, unit axis
  std::vector<Vec3> joint_origin_G_m;  ///< per link, origin of its child joint frame M (m)
  std::vector<char> dof_prismatic; ///< per DOF, 1 for translations

  void resize(const Topology& topology);
  /// Position in ground of a point fixed on a link (-1 = ground).
  Vec3 pointInGround(int link, const Vec3& p_L_m) const {
    return link < 0 ? p_L_m : Vec3(p_GL_m[link] + R_GL[link] * p_L_m);
  }
};

/// The fixed-via-point path of every wire and cartilage, resolved against a topology.
/// Immutable after construction; share it between threads.
class WirePaths {
 public:
  struct Point {
    int link = -1;  ///< -1 = ground
    Vec3 p_L_m = Vec3::Zero();
  };

  /// Requires a validated model and its topology. Throws std::invalid_argument if a point
  /// names an unknown body.
  WirePaths(const Model& model, const Topology& topology);

  int size() const { return static_cast<int>(names_.size()); }
  int ndof() const { return ndof_; }
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<Point>& points(int path) const { return points_[path]; }
  /// The DOFs row `path` of J may touch (sorted), i.e. its sparsity pattern.
  std::vector<int> dofsOf(int path) const;
  /// Empty N_l x N_G matrix with J's sparsity pattern (values zero, compressed).
  const SparseMatrixRM& jacobianPattern() const { return pattern_; }

 private:
  friend struct WireKinematicsData;
  friend void computeWireLengths(const WirePaths&, const PoseGeometry&,
                                 Eigen::Ref<Eigen::VectorXd>);
  friend void computeWireKinematics(const WirePaths&, const PoseGeometry&,
                                    WireKinematicsData&);
  struct PathLink {
    int link;         ///< link index
    int parent_slot;  ///< slot of the parent link in this path's list, -1 if the parent is
                      ///< the common ancestor (accumulation stops there)
    int dof_offset, dof_count;
    int value_offset; ///< position of the link's first DOF among the row's stored values
  };
  struct PathPoint {
    int slot;  ///< slot of the point's link in the path's PathLink list, -1 if the point is
               ///< on the common ancestor (or ground) and so moves no DOF of this row
  };
  int ndof_ = 0;
  std::vector<std::string> names_;
  std::vector<std::vector<Point>> points_;
  std::vector<std::vector<PathLink>> links_;      ///< per path, deepest-first order
  std::vector<std::vector<PathPoint>> point_slot_;
  std::vector<int> revolute_;                     ///< per DOF: 1 revolute, 0 prismatic
  SparseMatrixRM pattern_;
  int max_links_ = 0;
};

/// Results and scratch of the wire kinematics; allocate once per thread with the paths.
struct WireKinematicsData {
  explicit WireKinematicsData(const WirePaths& paths);
  Eigen::VectorXd length_m;       ///< N_l
  SparseMatrixRM J;               ///< N_l x N_G, dl/du (m per rad, m/m for translations)
  Eigen::VectorXd lengthening_speed_m_per_s;  ///< N_l, filled by computeLengtheningSpeeds
  // scratch
  std::vector<Vec3> seg_dir_, force_, moment_;
};

/// Lengths only (cheapest). lengths_m: size N_l.
void computeWireLengths(const WirePaths& paths, const PoseGeometry& pose,
                        Eigen::Ref<Eigen::VectorXd> lengths_m);

/// Lengths and the Jacobian into data.length_m and data.J.
void computeWireKinematics(const WirePaths& paths, const PoseGeometry& pose,
                           WireKinematicsData& data);

/// data.lengthening_speed_m_per_s = data.J * u; requires computeWireKinematics first.
/// u: generalized speeds (size N_G; rad/s and m/s).
void computeLengtheningSpeeds(const Eigen::Ref<const Eigen::VectorXd>& u,
                              WireKinematicsData& data);

}  // namespace somato
