// somato/plugin/kinematics/kinematics.h -- wire kinematics of a Simbody state.
#pragma once

#include <somato/core/paths/wire_kinematics.h>
#include <somato/plugin/system/system.h>

namespace somato {

/// Wire lengths, length Jacobian and lengthening speeds for states of one SomatoSystem.
/// Holds its own scratch (one per thread).
///
///   StateWireKinematics kin(sys);
///   kin.compute(state);          // state realized to Stage::Position (Velocity for speeds)
///   kin.data().length_m, kin.data().J, kin.data().lengthening_speed_m_per_s
class StateWireKinematics {
 public:
  explicit StateWireKinematics(const SomatoSystem& system);
  /// Lengths and J from a state realized to Stage::Position; with `with_speeds` also
  /// l̇ = J u from the state's u.
  void compute(const SimTK::State& state, bool with_speeds = true);
  /// Lengths only.
  void computeLengths(const SimTK::State& state);

  const WirePaths& paths() const { return paths_; }
  const WireKinematicsData& data() const { return data_; }
  const PoseGeometry& pose() const { return pose_; }

  /// The generalized forces (size ndof, N or N·m) that Simbody produces when the tensions T
  /// (size N_l, newtons, positive pulls) are applied as point forces along each path's
  /// segments on the bodies the points are fixed to: Simbody's own force accounting, the
  /// independent check of -J^T T. State realized to Stage::Position.
  Eigen::VectorXd generalizedForcesFromTensions(const SimTK::State& state,
                                                const Eigen::VectorXd& tensions_N) const;

 private:
  const SomatoSystem& system_;
  WirePaths paths_;
  WireKinematicsData data_;
  PoseGeometry pose_;
  Eigen::VectorXd u_;  // scratch copy of the state's speeds
};

}  // namespace somato
