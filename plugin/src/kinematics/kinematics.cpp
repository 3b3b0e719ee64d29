#include <somato/plugin/kinematics/kinematics.h>

#include <somato/plugin/system/convert.h>

#include <stdexcept>

namespace somato {

StateWireKinematics::StateWireKinematics(const SomatoSystem& system)
    : system_(system), paths_(system.model(), system.topology()), data_(paths_) {
  pose_.resize(system.topology());
  u_ = Eigen::VectorXd::Zero(system.ndof());
}

void StateWireKinematics::compute(const SimTK::State& state, bool with_speeds) {
  system_.fillPoseGeometry(state, pose_);
  computeWireKinematics(paths_, pose_, data_);
  if (with_speeds) {
    const SimTK::Vector& U = state.getU();
    for (int i = 0; i < u_.size(); ++i) u_[i] = U[i];
    computeLengtheningSpeeds(u_, data_);
  }
}

void StateWireKinematics::computeLengths(const SimTK::State& state) {
  system_.fillPoseGeometry(state, pose_);
  computeWireLengths(paths_, pose_, data_.length_m);
}

Eigen::VectorXd StateWireKinematics::generalizedForcesFromTensions(
    const SimTK::State& state, const Eigen::VectorXd& tensions_N) const {
  if (tensions_N.size() != paths_.size())
    throw std::invalid_argument("generalizedForcesFromTensions: expected " +
                                std::to_string(paths_.size()) + " tensions");
  const SimTK::SimbodyMatterSubsystem& matter = system_.matter();
  SimTK::Vector_<SimTK::SpatialVec> body_forces(matter.getNumBodies());
  body_forces.setToZero();
  // Simbody's station positions and its own normalisation, not the core segment rule: this is
  // the independent check of -J^T T for fixed paths. Pose-dependent paths take their current
  // points (links and stations) and segment directions from the core on this state.
  WireKinematicsData current(paths_);
  if (paths_.anyPoseDependent()) {
    PoseGeometry pose;
    system_.fillPoseGeometry(state, pose);
    computeWireKinematics(paths_, pose, current);
  }
  for (int i = 0; i < paths_.size(); ++i) {
    const int o = paths_.pointOffset(i), n = current.point_count[i];
    std::vector<SimTK::Vec3> p_G(n);
    auto station = [&](int k) { return toSimTK(current.point_L_m[o + k]); };
    auto body = [&](int k) -> const SimTK::MobilizedBody& {
      return system_.mobilizedBody(current.point_link[o + k]);
    };
    for (int k = 0; k < n; ++k) p_G[k] = body(k).findStationLocationInGround(state, station(k));
    const bool core_directions = paths_.poseDependent(i);
    for (int k = 0; k < n; ++k) {
      // The wire pulls point k towards its neighbours: T (u_k - u_{k-1}); pose-dependent
      // paths with the core's directions (a wrap's segments are not chords).
      SimTK::Vec3 f(0);
      if (core_directions) {
        f = toSimTK(Vec3(-lengthGradientAt(&current.segment_u_G[o], n, k)));
      } else {
        if (k + 1 < n) f += (p_G[k + 1] - p_G[k]).normalize();
        if (k > 0) f -= (p_G[k] - p_G[k - 1]).normalize();
      }
      matter.addInStationForce(state, body(k).getMobilizedBodyIndex(), station(k),
                               tensions_N[i] * f, body_forces);
    }
  }
  SimTK::Vector f;
  matter.multiplyBySystemJacobianTranspose(state, body_forces, f);
  Eigen::VectorXd out(f.size());
  for (int i = 0; i < f.size(); ++i) out[i] = f[i];
  // Moving points: -T dl/dq on their coordinates' DOFs.
  for (int i = 0; i < paths_.size(); ++i)
    for (int t = paths_.coordinateTermOffset(i); t < paths_.coordinateTermOffset(i + 1); ++t)
      out[paths_.coordinateTermDof(t)] -= tensions_N[i] * current.coordinate_term_dl_m[t];
  return out;
}

}  // namespace somato
