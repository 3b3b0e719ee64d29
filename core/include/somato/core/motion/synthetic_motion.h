// somato/core/motion/synthetic_motion.h -- a smooth synthetic motion of every skeletal joint of a
// model, with its exact generalized speeds (`somato motion synth`, the demo, tests and
// benchmarks).
//
// Pose coordinate i of a skeletal joint (pose-coordinate order of core/model/topology.h):
//   q_i(t) = c_i + a_i sin(omega_i t + phi_i),
//   c_i = middle of the coordinate's range, a_i = 0.4 x its width (rad or m); without a range
//         c_i = its default, a_i = 0.3 rad (rotation) or 0.02 m (translation); a custom
//         joint's coordinate has a range when its min and max are both finite;
//   omega_i = 2 pi (0.4 + 0.15 (i mod 5)) rad/s,  phi_i = 0.9 i rad.
// Virtual links keep their default pose relative to their parent (speed 0). Speeds u are the
// exact generalized speeds of that motion: pin and custom u = qdot; ball and free w_FM = J_left(r) rdot
// (model.h angularVelocityFromRotationVectorRate); free translation u = pdot.
//
// Example:
//   const SyntheticMotion synth(model, topology);
//   const SampledMotion m = synth.sample(2.0, 100.0);   // 201 frames, t = f / 100 s
#pragma once

#include <somato/core/model/model.h>
#include <somato/core/model/topology.h>

#include <Eigen/Core>

#include <vector>

namespace somato {

/// A motion sampled on a uniform grid.
struct SampledMotion {
  Eigen::VectorXd time_s;       ///< frames, t_f = f / rate (s)
  Eigen::MatrixXd coordinates;  ///< frames x ncoord pose coordinates (rad, m)
  Eigen::MatrixXd speeds;       ///< frames x ndof generalized speeds u (rad/s, m/s)
};

/// The synthetic motion of one model (see the file comment). Immutable; evaluate() is
/// thread-safe.
class SyntheticMotion {
 public:
  /// `topology` must be buildTopology(model).
  SyntheticMotion(const Model& model, const Topology& topology);

  /// Pose coordinates q (resized to ncoord; rad, m) and generalized speeds u (resized to
  /// ndof; rad/s, m/s) at time t_s (s).
  void evaluate(double t_s, Eigen::VectorXd& q, Eigen::VectorXd& u) const;

  /// floor(duration_s rate_Hz + 1e-9) + 1 frames at t_f = f / rate_Hz (s). Throws
  /// std::invalid_argument unless duration_s > 0 and rate_Hz > 0.
  SampledMotion sample(double duration_s, double rate_Hz) const;

  int ncoord() const { return static_cast<int>(centre_.size()); }
  int ndof() const { return ndof_; }

 private:
  struct Mobilizer {
    JointType type;
    int coord_offset, dof_offset, count;  ///< count: DOFs (custom joints)
  };
  Eigen::VectorXd default_, centre_, amplitude_, omega_, phase_;  ///< per pose coordinate
  std::vector<Mobilizer> mobilizers_;                             ///< per link, link order
  int ndof_ = 0;
};

}  // namespace somato
