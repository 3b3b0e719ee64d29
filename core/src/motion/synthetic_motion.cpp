// The synthetic motion of `somato motion synth` (see synthetic_motion.h).
#include <somato/core/motion/synthetic_motion.h>

#include <cmath>
#include <stdexcept>
#include <string>

namespace somato {

SyntheticMotion::SyntheticMotion(const Model& model, const Topology& topology)
    : default_(defaultCoordinates(model, topology)), ndof_(topology.ndof) {
  const int n = topology.ncoord;
  centre_ = amplitude_ = omega_ = phase_ = Eigen::VectorXd::Zero(n);
  for (const Link& L : topology.links) {
    mobilizers_.push_back({L.type, L.coord_offset, L.dof_offset, L.dof_count});
    if (L.is_virtual) continue;  // default pose: amplitude and frequency 0
    const Joint& J = model.joints[L.joint];
    for (int k = 0; k < L.coord_count; ++k) {
      const int i = L.coord_offset + k;
      omega_[i] = 2 * M_PI * (0.4 + 0.15 * (i % 5));
      phase_[i] = 0.9 * i;
      if (L.type == JointType::Custom) {  // its coordinate's range, when finite
        const JointCoordinate& c = J.coordinates[k];
        centre_[i] = default_[i];
        amplitude_[i] = c.rotational ? 0.3 : 0.02;  // rad, m
        if (std::isfinite(c.min) && std::isfinite(c.max)) {
          centre_[i] = 0.5 * (c.min + c.max);
          amplitude_[i] = 0.4 * (c.max - c.min);
        }
        continue;
      }
      const std::string coord = topology.coordinate_names[i].substr(J.name.size() + 1);
      const bool translation = coord[0] == 'p';
      centre_[i] = default_[i];
      amplitude_[i] = translation ? 0.02 : 0.3;  // m, rad
      for (const CoordinateRange& r : J.ranges)
        if (r.coordinate == coord) {
          centre_[i] = 0.5 * (r.min + r.max);
          amplitude_[i] = 0.4 * (r.max - r.min);
        }
    }
  }
}

void SyntheticMotion::evaluate(double t_s, Eigen::VectorXd& q, Eigen::VectorXd& u) const {
  const int n = ncoord();
  q.resize(n);
  u.setZero(ndof_);
  Vec3 r, rdot;
  // Coordinates and their rates, one oscillation each.
  auto rate = [&](int i) {
    return amplitude_[i] * omega_[i] * std::cos(omega_[i] * t_s + phase_[i]);
  };
  for (int i = 0; i < n; ++i)
    q[i] = amplitude_[i] == 0 ? default_[i]
                              : centre_[i] + amplitude_[i] * std::sin(omega_[i] * t_s + phase_[i]);
  // Generalized speeds per mobilizer.
  for (const Mobilizer& m : mobilizers_) {
    const int c = m.coord_offset, d = m.dof_offset;
    switch (m.type) {
      case JointType::Free:
        for (int k = 0; k < 3; ++k) u[d + 3 + k] = rate(c + 3 + k);
        [[fallthrough]];
      case JointType::Ball:
        for (int k = 0; k < 3; ++k) {
          r[k] = q[c + k];
          rdot[k] = rate(c + k);
        }
        u.segment<3>(d) = angularVelocityFromRotationVectorRate(r, rdot);
        break;
      case JointType::Pin:
        u[d] = rate(c);
        break;
      case JointType::Weld:
        break;
      case JointType::Custom:  // u = dq/dt
        for (int k = 0; k < m.count; ++k) u[d + k] = rate(c + k);
        break;
    }
  }
}

SampledMotion SyntheticMotion::sample(double duration_s, double rate_Hz) const {
  if (!(duration_s > 0) || !(rate_Hz > 0))
    throw std::invalid_argument("synthetic motion: duration and rate must be > 0");
  const int frames = static_cast<int>(std::floor(duration_s * rate_Hz + 1e-9)) + 1;
  SampledMotion m;
  m.time_s.resize(frames);
  m.coordinates.resize(frames, ncoord());
  m.speeds.resize(frames, ndof_);
  Eigen::VectorXd q, u;
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate_Hz;
    evaluate(t, q, u);
    m.time_s[f] = t;
    m.coordinates.row(f) = q.transpose();
    m.speeds.row(f) = u.transpose();
  }
  return m;
}

}  // namespace somato
