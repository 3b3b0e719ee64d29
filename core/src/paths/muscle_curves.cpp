// Hill-type muscle curves (see muscle_curves.h).
#include <somato/core/paths/muscle_curves.h>

#include <algorithm>
#include <cmath>

namespace somato {

double activeForceLength(double normalized_length, double width_gamma) {
  const double d = normalized_length - 1;
  return std::exp(-d * d / width_gamma);
}

double forceVelocity(double v, double af, double lengthening_plateau) {
  if (v <= -1) return 0;
  if (v <= 0) return (1 + v) / (1 - v / af);
  const double c = (1 + 1 / af) / (lengthening_plateau - 1);
  return lengthening_plateau - (lengthening_plateau - 1) / (1 + c * v);
}

FiberState muscleFiberState(const MuscleCurveParams& p, double unit_length_m,
                            double unit_speed_m_per_s) {
  FiberState s;
  const double lopt = p.optimal_fiber_length_m;
  const double h = lopt * std::sin(p.pennation_angle_rad);  // constant fibre "height"
  const double along = std::max(0.0, unit_length_m - p.tendon_slack_length_m);
  s.fiber_length_m = std::sqrt(along * along + h * h);
  s.cos_pennation = s.fiber_length_m > 0 ? along / s.fiber_length_m : 1;
  if (h == 0) s.cos_pennation = 1;
  s.fiber_speed_m_per_s = s.cos_pennation * unit_speed_m_per_s;
  s.force_length = activeForceLength(s.fiber_length_m / lopt, p.width_gamma);
  s.force_velocity = forceVelocity(
      s.fiber_speed_m_per_s / (p.max_contraction_velocity_per_s * lopt), p.af,
      p.lengthening_plateau);
  s.capacity_fraction = std::max(p.min_fraction,
                                 s.force_length * s.force_velocity * s.cos_pennation);
  return s;
}

}  // namespace somato
