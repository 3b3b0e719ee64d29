// somato/core/motion/retarget.h -- BVH motion onto a model: a retargeting map and the coordinate
// trajectory it gives (docs/retargeting.md).
//
// Principle: every mapped model body takes the *global orientation* of a BVH joint's segment,
// corrected by a fixed rest rotation:
//     R_G,body(f) = C * R_G,bvh(f) * C^T * R_rest
// where C turns BVH world axes into model world axes (`axes`), R_G,bvh(f) is the BVH joint's
// global orientation at frame f relative to the BVH rest pose (bvh.h), and R_rest is the
// segment's orientation in the BVH rest pose relative to the model's neutral pose, in model
// world axes (e.g. a T-pose right upper arm is abducted 90 deg: rest=x:-90). The model joints
// between a mapped body and the nearest already-determined ancestor (a *chain*, e.g. the five
// lumbar joints between the pelvis and L1) share the relative rotation: evenly, by explicit
// weights, or per rotation-vector component in proportion to each joint's range; the last
// joint of the chain (the mapped body's own) takes the exact remainder, so the mapped body's
// orientation equals its target unless a projection (`keep=`, pins) or clamping changes it.
// Chains are computed from the model's actual (projected, clamped) parent orientations, so
// what one joint cannot do is passed on to the next mapped body below it.
//
// The root (a free joint to ground) also gets a position: the mean global position of the
// `origin=` BVH joints (default: the BVH root), times `unit` (m per BVH unit) and `scale`,
// turned by C, plus `offset` (m, model world).
//
// Model joints that are neither mapped nor in a chain keep the model's default pose; virtual
// links are not written at all (inverse dynamics balances them, plugin/analysis/analysis.h).
#pragma once

#include <somato/core/model/diagnostics.h>
#include <somato/core/model/topology.h>
#include <somato/core/motion/bvh.h>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace somato {

/// How a chain of model joints shares the relative rotation of its mapped body.
enum class SpreadMode {
  Even,     ///< equal scalar weights over the chain's ball and pin joints (free, weld: 0)
  Weights,  ///< explicit scalar weights per joint (listed joints; others 0; sum 1)
  Range     ///< per rotation-vector component, in proportion to each ball joint's range on
            ///< that side (joints without that range: even share)
};

/// One `body` line of a map.
struct RetargetBody {
  std::string body;       ///< model body name
  std::string bvh_joint;  ///< BVH joint whose segment orientation the body takes
  Eigen::Matrix3d R_rest = Eigen::Matrix3d::Identity();  ///< rest=, model world axes
  SpreadMode spread = SpreadMode::Even;
  std::vector<std::pair<std::string, double>> weights;  ///< spread=J:w,... (model joints)
  int keep_axis = -1;  ///< keep=x|y|z: only the twist about that axis of the body's own
                       ///< (ball) joint is kept; -1 = keep all
  /// align=BODY:JOINT[/end]: after rest=, turn the segment by the smallest rotation that
  /// lays the model's neutral bone (this body's origin to BODY's origin) along the BVH rest
  /// bone (bvh_joint to JOINT, or to JOINT's first End Site with /end). Empty: no alignment.
  std::string align_body, align_bvh;
  bool align_end = false;
  int line = 0;
};

/// One `limb` line: consecutive ball joints, proximal to distal (`limb hip_r knee_r ankle_r`).
/// After the chains are solved, the bodies moved by all but the last joint may turn about
/// their own long axes (the line from their joint centre to the next joint's centre) so that
/// the limb's joints come inside their ranges: the orientation of the last body and of the
/// first joint's parent and every joint centre's position are unchanged (only the twist of
/// the intermediate segments, which a BVH bone direction does not fix, is redistributed).
struct RetargetLimb {
  std::vector<std::string> joints;
  int line = 0;
};

/// A parsed map file (format in docs/retargeting.md).
struct RetargetMap {
  std::string path;
  Eigen::Matrix3d C = Eigen::Matrix3d::Identity();  ///< model = C * bvh (axes)
  double unit_m = 1.0;                              ///< metres per BVH length unit (unit)
  int first_frame = 0;                              ///< first_frame: earlier frames are not motion
  // root BVHJOINT MODELJOINT [origin=J,..] [scale=S] [offset=x,y,z]
  std::string root_bvh, root_joint;
  std::vector<std::string> root_origin;  ///< BVH joints averaged for the root position
  double root_scale = 1.0;
  Eigen::Vector3d root_offset_m = Eigen::Vector3d::Zero();
  int root_line = 0;
  std::vector<RetargetBody> bodies;
  std::vector<RetargetLimb> limbs;
};

/// Reads a map file. Throws InputError listing every problem as file:line (unknown
/// directive or key, bad number, bad axis, axes that are not a proper rotation, duplicate
/// body, missing root/axes/unit).
RetargetMap readRetargetMap(const std::string& path);
RetargetMap parseRetargetMap(const std::string& text, const std::string& file_label = "<string>");

/// A coordinate outside its range in one frame (before clamping): a pose coordinate outside
/// its box range, or, for a joint with an anatomical limit (JointLimit, model.h), a joint
/// angle outside its (possibly coupled) range.
struct RangeViolation {
  int frame = 0;  ///< output row
  double time_s = 0;
  std::string coordinate;              ///< e.g. "hip_r.rz"; joint angles "knee_r:axial_rotation"
  double value = 0, min = 0, max = 0;  ///< rad (or m); joint angles: the range at this frame
  double excess() const { return value < min ? min - value : value - max; }  ///< > 0
};

struct RetargetOptions {
  double start_s = -1;  ///< first output time (BVH time, s); < 0: the map's first_frame
  double end_s = -1;    ///< last output time (s); < 0: the last frame
  bool clamp = false;   ///< clamp coordinates into their ranges (violations still reported);
                        ///< joints with an anatomical limit: its angles, not the box ranges.
                        ///< Limb joints are clamped after the limb's redistribution, others
                        ///< as their chain is solved: a motion inside every range is unchanged.
};

struct RetargetResult {
  Eigen::VectorXd time_s;             ///< BVH time of each output frame (frame * frame time)
  std::vector<int> bvh_frame;         ///< BVH frame of each output row
  std::vector<std::string> labels;    ///< coordinate names written (skeletal links only)
  std::vector<int> label_coordinate;  ///< index of each label in Topology::coordinate_names
  Eigen::MatrixXd q;                  ///< frames x ncoord (all coordinates; virtual links default)
  std::vector<RangeViolation> violations;
  std::vector<std::string> unused_bvh_joints;  ///< BVH joints with rotation channels no body uses
};

/// A map checked against a BVH file and a model (joint/body names resolved, chains built).
class Retargeter {
 public:
  /// Throws InputError naming map file:line for unknown BVH joints, model bodies or joints,
  /// a root that is not a free joint to ground, a body without a mapped ancestor, weights
  /// naming joints outside the chain or not summing to 1, keep= on a joint that is not ball,
  /// chain joints with rotated joint frames (not supported).
  Retargeter(const RetargetMap& map, const BvhFile& bvh, const Model& model,
             const Topology& topology);

  /// Retargets frames [start, end] (options). Throws std::invalid_argument for an empty or
  /// out-of-file time window.
  RetargetResult run(const RetargetOptions& options = {}) const;

  /// One frame: coordinates (size ncoord, defaults where not mapped), without clamping.
  Eigen::VectorXd frame(int bvh_frame, bool clamp = false) const;

  struct ChainJoint {
    int link;            ///< topology link moved by this joint
    double weight;       ///< scalar weight (Even/Weights)
    Eigen::Vector3d w3;  ///< per-component weights (Range)
  };
  struct Chain {
    int body_row;  ///< index into map.bodies
    int link;      ///< mapped link
    int top;       ///< link whose orientation is known before (-1 = ground)
    int bvh_joint;
    Eigen::Matrix3d R_rest;          ///< rest= with align= applied
    std::vector<ChainJoint> joints;  ///< from the top down; back() is the mapped link's joint
  };
  const std::vector<Chain>& chains() const { return chains_; }

  /// A `limb` line resolved: links[k] is moved by the k-th joint; axis[k] (k < n-1) is the
  /// unit long axis of links[k] in its own frame; ranges per joint (component, min, max; rad);
  /// limit[k]: index of the joint's anatomical limit in Model::joint_limits (-1: none), which
  /// then replaces its box ranges.
  struct Limb {
    std::vector<int> links;
    std::vector<Eigen::Vector3d> axis;
    std::vector<std::vector<std::pair<int, Eigen::Vector2d>>> ranges;
    std::vector<int> limit;
    int line = 0;
  };
  const std::vector<Limb>& limbs() const { return limbs_; }

 private:
  Eigen::VectorXd solve(const BvhPose& pose, bool clamp, std::vector<Eigen::Matrix3d>& R_GL) const;
  void clampCoordinates(int link, Eigen::Ref<Eigen::VectorXd> q) const;
  void redistribute(const Limb& limb, Eigen::Ref<Eigen::VectorXd> q,
                    std::vector<Eigen::Matrix3d>& R_GL) const;
  void clampLimb(const Limb& limb, Eigen::Ref<Eigen::VectorXd> q,
                 std::vector<Eigen::Matrix3d>& R_GL) const;

  RetargetMap map_;
  const BvhFile& bvh_;
  const Model& model_;
  const Topology& topo_;
  std::vector<Chain> chains_;
  std::vector<Limb> limbs_;
  std::vector<int> origin_joints_;
  std::vector<int> limit_of_link_;  ///< per topology link: index in Model::joint_limits or -1
  std::vector<char> in_limb_;       ///< per topology link: moved by a joint of a `limb` line
  int root_link_ = -1;
  int root_bvh_ = -1;
  Eigen::VectorXd q0_;
};

/// Forward kinematics of the link frames at pose coordinates q (size ncoord): orientation
/// R_GL and origin p_GL (m) of every link in ground. Throws std::invalid_argument for a model
/// with custom joints (the Retargeter rejects such models with an InputError).
void linkPoses(const Topology& topology, const Eigen::VectorXd& q,
               std::vector<Eigen::Matrix3d>& R_GL, std::vector<Eigen::Vector3d>& p_GL);

/// Rotation of `angle_rad` about the unit axis `axis_unit` closest to R (the twist of the
/// swing-twist decomposition R = R_twist * R_swing), angle in (-pi, pi].
double twistAngle(const Eigen::Matrix3d& R, const Eigen::Vector3d& axis_unit);

}  // namespace somato
