// somato/core/model/topology.h -- the multibody layout derived from a Model: the tree of links
// (bodies and virtual links) with their mobilizers, and the generalized coordinate order.
//
// Link order: a stable topological sort of the mobilizers -- joints and virtual links in file
// order (all joints first, then all virtual links), each placed after its parent. Bodies no
// joint moves do not exist (loading rejects them). The plugin adds Simbody mobilized bodies in
// exactly this order, so Simbody's u vector and ours coincide.
//
// Generalized speeds u (the DOF; N_G = ndof) per link, in link order:
//   free : wx wy wz vx vy vz  -- angular velocity w_FM of the child joint frame M relative to
//                                the parent joint frame F, expressed in F; then the velocity of
//                                M's origin in F, expressed in F (Simbody's Free mobilizer)
//   ball : wx wy wz           -- w_FM expressed in F (Simbody's Ball mobilizer)
//   pin  : angle              -- rate of the angle about the pin axis
//   weld : (none)
//   custom: one per coordinate, in the joint's order -- the coordinate's rate dq/dt
//           (rad/s or m/s; Simbody's FunctionBased mobilizer, core/model/custom_joint.h)
// DOF names are "<joint>.wx" ... "<joint>.angle"; a virtual link's implicit joint has the
// link's name; a custom joint's DOFs are named by its coordinates' names ("knee_angle_r"),
// which must be unique in the model.
//
// Pose coordinates (pose files, default pose): free "rx ry rz px py pz", ball "rx ry rz"
// (rotation vector r_FM in F, rad; position p_FM in F, m), pin "angle" (rad), custom: its
// coordinates' values (rad or m), named as its DOFs (q = the coordinate, u = dq/dt).
#pragma once

#include <somato/core/model/model.h>

#include <string>
#include <vector>

namespace somato {

/// One link of the tree with the mobilizer that connects it to its parent.
struct Link {
  std::string name;        ///< body or virtual link name (== joint name for virtual links)
  std::string joint_name;  ///< joint name (DOF name prefix)
  bool is_virtual = false;
  int element = -1;  ///< index into Model::bodies, or Model::virtual_links if virtual
  int joint = -1;    ///< index into Model::joints (-1 for virtual links)
  int parent = -1;   ///< parent link index, -1 = ground
  int depth = 1;     ///< ground = 0
  JointType type = JointType::Ball;
  FramePose X_PF;  ///< parent joint frame in the parent link's frame
  FramePose X_LM;  ///< child joint frame in this link's frame
  Vec3 pin_axis_F = Vec3::UnitZ();
  int dof_offset = 0;  ///< first generalized speed of this link's mobilizer
  int dof_count = 0;
  int coord_offset = 0;  ///< first pose coordinate (rotation vector / angle layout)
  int coord_count = 0;
};

struct Topology {
  std::vector<Link> links;                    ///< parent before child
  std::vector<std::string> dof_names;         ///< size ndof
  std::vector<std::string> coordinate_names;  ///< pose coordinates, size ncoord
  std::vector<int> dof_link;                  ///< link owning each DOF, size ndof
  /// Per DOF: 1 for a translation (m/s: a free joint's v, a custom joint's translational
  /// coordinate), 0 for a rotation (rad/s). Pose coordinates of a link are laid out as its
  /// DOFs, so coordinate_translation says the same per pose coordinate (m or rad).
  std::vector<char> dof_translation;
  std::vector<char> coordinate_translation;  ///< per pose coordinate, size ncoord
  int ndof = 0;
  int ncoord = 0;

  /// Link index of a body, virtual link or "ground" (-1). Returns -2 if the name is unknown.
  int findLink(const std::string& name) const;
  /// True if `ancestor` is `link` or one of its ancestors (-1 = ground is everyone's).
  bool isAncestorOrSelf(int ancestor, int link) const;
  /// Lowest common ancestor of two links (-1 = ground).
  int commonAncestor(int a, int b) const;
  int findDof(const std::string& name) const;         ///< -1 if unknown
  int findCoordinate(const std::string& name) const;  ///< -1 if unknown
};

/// Builds the layout. Requires a model that passed validation (model_xml.h: validate());
/// throws std::invalid_argument on a model that is not a tree, and InputError (the joint's
/// file:line) for a custom joint that does not resolve (resolveCustomJoint) or a DOF name
/// used twice (a custom joint's coordinate named as another DOF).
Topology buildTopology(const Model& model);

/// The default pose of the model as pose coordinates (size ncoord).
Eigen::VectorXd defaultCoordinates(const Model& model, const Topology& topology);

}  // namespace somato
