// somato/plugin/kinematics/moment_arms.h -- moment arms of paths over a coordinate sweep, and the
// world poses of all bodies of a state (for pictures and bodies.sto).
//
// Moment arm of path i about pose coordinate c (docs/method.md section 3, docs/model-tools.md):
//   r_i(q) = -dl_i/dq_c = -J_i(q) du/dq_c
// where J = dl/du is the analytic length Jacobian (StateWireKinematics) and du/dq_c maps a rate of
// the pose coordinate to generalized speeds:
//   pin angle             : du/dq_c = e_d (the pin's DOF)
//   ball/free rotation r_k : du/dq_c = J_l(r) e_k on the mobilizer's three rotational DOFs
//                            (w_FM = J_l(r) rdot, see model.h); equals e_k when r is parallel
//                            to axis k (e.g. r = 0 except component k)
//   free position p_k      : du/dq_c = e_(3+k) (v_FM = d/dt p_FM, both in F)
// Virtual links (MomentArmOptions::virtual_links):
//   Balanced (default): at every pose the virtual links are re-balanced (VirtualLinkBalance,
//     virtual_links.h), and the moment arm is the total derivative along the balanced motion,
//       r_i = -dl_i/dq_c = -J_i (du/dq_c + du_VL/dq_c),
//     du_VL/dq_c the links' speeds that VirtualLinkBalance::solveSpeeds gives for the skeletal
//     speeds du/dq_c. So a muscle ending on a link (e.g. a biceps head on the junction of
//     Figure 5) has its true moment arm about the distal joints, over the whole range.
//   Fixed: the links stay at their pose in q relative to their parent (du_VL/dq_c = 0), the
//     partial derivative; a muscle ending on a link fixed to the humerus has no elbow moment
//     arm, its tendon beyond the link carries it.
//   Models without virtual links give the same result either way.
// Units: m per rad for rotational coordinates, m per m (dimensionless) for positions.
// A positive moment arm means the path shortens when the coordinate increases, so its
// tension produces a positive generalized force along that coordinate.
//
//   SomatoSystem sys(loadModel("models/arm_biceps.xml"));
//   const MomentArms ma(sys);
//   const int c = findSweepCoordinate(sys.topology(), "elbow.angle");
//   MomentArmSweep s = ma.sweep(sys.model().findWire("brachialis"), c,
//                               defaultCoordinates(sys.model(), sys.topology()), 0, 2, 21);
#pragma once

#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include <memory>
#include <string>
#include <vector>

namespace somato {

/// The pose coordinate a name denotes: a coordinate name ("shoulder.rz", "elbow.angle") or a
/// DOF name, mapped onto its pose coordinate (".wx/.wy/.wz" -> ".rx/.ry/.rz", ".vx/.vy/.vz"
/// -> ".px/.py/.pz", ".angle" -> ".angle"). Returns the index into
/// Topology::coordinate_names, or -1 if the name is neither.
int findSweepCoordinate(const Topology& topology, const std::string& name);

/// True if pose coordinate `coordinate` is a rotation (rad), false for a position (m).
bool isRotationalCoordinate(const Topology& topology, int coordinate);

/// du/dq_c at pose coordinates q (size ncoord): writes du_dq (resized to ndof on first use;
/// rad/s per rad/s, or m/s per m/s). Throws std::out_of_range for a bad coordinate index.
void speedsPerCoordinateRate(const Topology& topology, const Eigen::VectorXd& q, int coordinate,
                             Eigen::VectorXd& du_dq);

/// One sample of a sweep.
struct MomentArmSample {
  double coordinate = 0;    ///< value of the swept coordinate (rad or m)
  double length_m = 0;      ///< path length
  double moment_arm_m = 0;  ///< -dl/dq_c (m/rad; dimensionless for a position coordinate)
};
using MomentArmSweep = std::vector<MomentArmSample>;

/// How virtual links move while a coordinate is swept (see the top of this file).
enum class VirtualLinkMode {
  Balanced,  ///< re-balanced at every pose; moment arm = total derivative (default)
  Fixed,     ///< held at their pose relative to their parent; partial derivative
};

struct MomentArmOptions {
  VirtualLinkMode virtual_links = VirtualLinkMode::Balanced;
  /// Options of the balance (Balanced mode only).
  VirtualLinkOptions balance;
};

class MomentArms;

/// The per-run data of MomentArms (one per thread): the state, whose link poses warm-start the
/// balance along a sweep, the wire kinematics, the balance's workspace and the results of the
/// last compute.
class MomentArmsWorkspace {
 public:
  explicit MomentArmsWorkspace(const MomentArms& arms);
  /// Lengths (size N_l, m) and moment arms (size N_l) of the last compute.
  const Eigen::VectorXd& length_m() const { return length_m_; }
  const Eigen::VectorXd& moment_arm_m() const { return moment_arm_m_; }
  /// Report of the last compute's balance (poses, then speeds; Ok if the links are fixed).
  const VirtualLinkReport& status() const { return status_; }
  /// Pose coordinates of the last compute (virtual links balanced), size ncoord.
  Eigen::VectorXd coordinates() const;
  /// The wire kinematics of the last compute's pose.
  const StateWireKinematics& kinematics() const { return kin_; }

 private:
  friend class MomentArms;
  const SomatoSystem& system_;
  StateWireKinematics kin_;
  SimTK::State state_;
  std::unique_ptr<VirtualLinkWorkspace> balance_;  ///< null: links fixed
  VirtualLinkReport status_;
  bool warm_ = false;  ///< state_ holds balanced link poses
  Eigen::VectorXd du_dq_, u_, q_, length_m_, moment_arm_m_;
};

/// Moment arms of all paths (wires, then cartilages: WirePaths rows) of one system. Immutable
/// once built; the results go to a MomentArmsWorkspace.
class MomentArms {
 public:
  /// Throws std::invalid_argument for bad balance options (VirtualLinkBalance).
  explicit MomentArms(const SomatoSystem& system, MomentArmOptions options = {});

  /// At pose coordinates q (size ncoord): lengths (size N_l, m) and moment arms about
  /// coordinate c (size N_l) into ws.length_m() and ws.moment_arm_m(). Balanced mode (with
  /// virtual links): the virtual-link entries of q are only the starting guess of the
  /// balance on the workspace's first call; later calls start from the previous call's
  /// balanced link poses (warm start along a sweep). ws.status() tells whether the balance
  /// converged. Throws std::out_of_range for a bad coordinate index, std::invalid_argument for
  /// a wrong size of q.
  void compute(const Eigen::VectorXd& q, int coordinate, MomentArmsWorkspace& ws) const;
  /// True if the links are re-balanced (Balanced mode and the model has virtual links).
  bool balanced() const { return balance_ != nullptr; }
  const SomatoSystem& system() const { return system_; }
  /// The paths (names and points), rows of the results.
  const WirePaths& paths() const { return paths_; }

  /// Path `path` with coordinate c swept over n >= 1 equally spaced values from `from` to
  /// `to` (n == 1: `from` only); every other coordinate as in `base` (size ncoord).
  /// Throws std::out_of_range for a bad path or coordinate, std::invalid_argument for n < 1.
  MomentArmSweep sweep(int path, int coordinate, const Eigen::VectorXd& base, double from,
                       double to, int n, MomentArmsWorkspace& ws) const;
  /// The same with a workspace made for the call.
  MomentArmSweep sweep(int path, int coordinate, const Eigen::VectorXd& base, double from,
                       double to, int n) const;

 private:
  friend class MomentArmsWorkspace;
  const SomatoSystem& system_;
  WirePaths paths_;
  std::unique_ptr<VirtualLinkBalance> balance_;  ///< null: links fixed
};

/// World pose of every Model::bodies entry (in model order) in a state realized to at least
/// Stage::Position: R_GB (orientation of the body frame in ground) and p_GB_m (origin, m).
/// The vectors are resized to the number of bodies on first use; no allocation afterwards.
void computeBodyPoses(const SomatoSystem& system, const SimTK::State& state,
                      std::vector<Mat3>& R_GB, std::vector<Vec3>& p_GB_m);

/// Column labels of the body pose table: per body "<body>.px .py .pz .rx .ry .rz".
std::vector<std::string> bodyPoseLabels(const Model& model);

/// One row of the body pose table (size 6 * bodies): per body the position p_GB (m) and the
/// rotation vector of R_GB (rad, angle in [0, pi]), in bodyPoseLabels order.
void bodyPoseRow(const std::vector<Mat3>& R_GB, const std::vector<Vec3>& p_GB_m,
                 Eigen::Ref<Eigen::VectorXd> row);

}  // namespace somato
