// somato/core/paths/muscle_curves.h -- a Hill-type muscle's active force capacity as a function
// of its fibre length and speed with a rigid tendon (OpenSim's "physiological" static
// optimisation, use_muscle_physiology): F_cap = F_max fl(l~) fv(v~) cos(alpha).
//
// Notation (SI: m, m/s, rad):
//   l_MT   musculotendon length (m): the muscle wire plus every wire in series with it
//   l_ts   tendon slack length (m); rigid tendon: the fibre's length along the tendon is
//          l_MT - l_ts
//   l_opt  optimal fibre length (m), alpha_0 the pennation at l_opt, v_max (l_opt per s)
//   l_f    fibre length: constant-thickness pennation, l_f sin(alpha) = l_opt sin(alpha_0),
//          l_f cos(alpha) = l_MT - l_ts, so l_f = sqrt((l_MT - l_ts)^2 + (l_opt sin a0)^2)
//   l~ = l_f / l_opt,   v~ = (dl_f/dt) / (v_max l_opt)  (v~ > 0 lengthening, < 0 shortening);
//   dl_f/dt = cos(alpha) dl_MT/dt (rigid tendon)
// Curves (Thelen 2003, J Biomech Eng 125:70, the shapes of OpenSim's Thelen2003Muscle):
//   active force-length  fl(l~) = exp(-(l~ - 1)^2 / gamma),  gamma = 0.45
//   force-velocity, shortening (v~ <= 0):  fv = (1 + v~) / (1 - v~ / A_f),  A_f = 0.25,
//                                          0 for v~ <= -1
//   lengthening (v~ > 0):  fv = F_len - (F_len - 1) / (1 + c v~),  F_len = 1.8 (Thelen's
//                          eccentric plateau), c = (1 + 1/A_f) / (F_len - 1) so that value
//                          and slope are continuous at v~ = 0 (slope 1 + 1/A_f = 5)
// The capacity is floored at min_fraction F_max (default 1 %): a criterion divides by it and
// a fibre far from its optimum still has some force.
//
// No allocation; thread-safe.
#pragma once

namespace somato {

/// The parameters of one muscle's curves (SI).
struct MuscleCurveParams {
  double optimal_fiber_length_m = 0;   ///< l_opt (> 0)
  double tendon_slack_length_m = 0;    ///< l_ts (>= 0)
  double pennation_angle_rad = 0;      ///< alpha_0 at l_opt, in [0, pi/2)
  double max_contraction_velocity_per_s = 10;  ///< v_max (l_opt per s, > 0)
  double width_gamma = 0.45;           ///< force-length width gamma (dimensionless, > 0)
  double af = 0.25;                    ///< force-velocity shape A_f (> 0)
  double lengthening_plateau = 1.8;    ///< F_len (> 1)
  double min_fraction = 0.01;          ///< capacity floor, fraction of F_max (in (0, 1])
};

/// Active force-length multiplier fl(l~) (dimensionless, in (0, 1], 1 at l~ = 1).
double activeForceLength(double normalized_length, double width_gamma = 0.45);
/// Force-velocity multiplier fv(v~) (dimensionless, 0 at v~ <= -1, 1 at 0, -> F_len).
double forceVelocity(double normalized_velocity, double af = 0.25, double lengthening_plateau = 1.8);

/// The state of one muscle's fibre at a musculotendon length and lengthening speed.
struct FiberState {
  double fiber_length_m = 0;         ///< l_f (m)
  double fiber_speed_m_per_s = 0;    ///< dl_f/dt (m/s, > 0 lengthening)
  double cos_pennation = 1;          ///< cos(alpha)
  double force_length = 1;           ///< fl(l~)
  double force_velocity = 1;         ///< fv(v~)
  /// fl fv cos(alpha), floored at min_fraction: the capacity F_cap / F_max along the unit.
  double capacity_fraction = 1;
};

/// Fibre state and capacity of a muscle whose unit has length l_MT (m) and lengthening speed
/// ldot_MT (m/s). A unit shorter than the tendon (l_MT < l_ts) has a fibre of length
/// l_opt sin(alpha_0) (fully pennate; then fl is small). Preconditions as in
/// MuscleCurveParams (not checked; the model reader checks the file's values).
FiberState muscleFiberState(const MuscleCurveParams& params, double unit_length_m,
                            double unit_speed_m_per_s);

}  // namespace somato
