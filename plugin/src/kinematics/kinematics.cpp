#include <somato/plugin/kinematics/kinematics.h>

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
  // the independent check of -J^T T.
  for (int i = 0; i < paths_.size(); ++i) {
    const auto& pts = paths_.points(i);
    std::vector<SimTK::Vec3> p_G(pts.size());
    for (size_t k = 0; k < pts.size(); ++k) {
      const SimTK::Vec3 station(pts[k].p_L_m.x(), pts[k].p_L_m.y(), pts[k].p_L_m.z());
      p_G[k] = system_.mobilizedBody(pts[k].link).findStationLocationInGround(state, station);
    }
    for (size_t k = 0; k < pts.size(); ++k) {
      // The wire pulls point k towards its neighbours: T (u_k - u_{k-1}).
      SimTK::Vec3 f(0);
      if (k + 1 < pts.size()) f += (p_G[k + 1] - p_G[k]).normalize();
      if (k > 0) f -= (p_G[k] - p_G[k - 1]).normalize();
      const SimTK::MobilizedBody& mb = system_.mobilizedBody(pts[k].link);
      const SimTK::Vec3 station(pts[k].p_L_m.x(), pts[k].p_L_m.y(), pts[k].p_L_m.z());
      matter.addInStationForce(state, mb.getMobilizedBodyIndex(), station, tensions_N[i] * f,
                               body_forces);
    }
  }
  SimTK::Vector f;
  matter.multiplyBySystemJacobianTranspose(state, body_forces, f);
  Eigen::VectorXd out(f.size());
  for (int i = 0; i < f.size(); ++i) out[i] = f[i];
  return out;
}

}  // namespace somato
