// The Hill-type curves of core/paths/muscle_curves.h: values at the points that define them,
// continuity and slope of force-velocity at v = 0 by finite differences, the pennation
// geometry (constant fibre height) and the fibre speed as the derivative of the fibre length.
#include <somato/core/paths/muscle_curves.h>

#include <gtest/gtest.h>

#include <cmath>

namespace somato {
namespace muscle_curves_test {

TEST(MuscleCurves, ForceLengthIsThelensGaussian) {
  EXPECT_DOUBLE_EQ(activeForceLength(1.0), 1.0);
  // fl(1 +- d) = exp(-d^2 / 0.45): symmetric; half force at d = sqrt(0.45 ln 2) = 0.5585
  EXPECT_NEAR(activeForceLength(1.5), std::exp(-0.25 / 0.45), 1e-15);
  EXPECT_NEAR(activeForceLength(0.5), activeForceLength(1.5), 1e-15);
  EXPECT_NEAR(activeForceLength(1 + std::sqrt(0.45 * std::log(2.0))), 0.5, 1e-12);
  EXPECT_NEAR(activeForceLength(1.2, 0.1), std::exp(-0.4), 1e-15);
}

TEST(MuscleCurves, ForceVelocityIsContinuousWithItsSlopeAtZero) {
  EXPECT_DOUBLE_EQ(forceVelocity(0), 1.0);
  EXPECT_DOUBLE_EQ(forceVelocity(-1), 0.0);
  EXPECT_DOUBLE_EQ(forceVelocity(-2), 0.0);
  EXPECT_NEAR(forceVelocity(-0.5), 0.5 / 3.0, 1e-15);  // (1 - 0.5) / (1 + 0.5 / 0.25)
  EXPECT_NEAR(forceVelocity(1e6), 1.8, 1e-5);           // the eccentric plateau
  const double h = 1e-6;
  const double left = (forceVelocity(0) - forceVelocity(-h)) / h;
  const double right = (forceVelocity(h) - forceVelocity(0)) / h;
  EXPECT_NEAR(left, 1 + 1 / 0.25, 1e-4);
  EXPECT_NEAR(right, 1 + 1 / 0.25, 1e-4);
  // monotone increasing over the range
  for (double v = -1; v < 3; v += 0.01) EXPECT_LE(forceVelocity(v), forceVelocity(v + 0.01));
}

TEST(MuscleCurves, FiberStateKeepsItsHeightAndItsSpeedIsTheLengthsDerivative) {
  MuscleCurveParams p;
  p.optimal_fiber_length_m = 0.1;
  p.tendon_slack_length_m = 0.25;
  p.pennation_angle_rad = 0.3;
  p.max_contraction_velocity_per_s = 10;
  const double l_MT = 0.36, v_MT = -0.2;
  const FiberState s = muscleFiberState(p, l_MT, v_MT);
  const double along = l_MT - p.tendon_slack_length_m;
  EXPECT_NEAR(s.fiber_length_m * s.cos_pennation, along, 1e-15);
  const double sin_a = std::sqrt(1 - s.cos_pennation * s.cos_pennation);
  EXPECT_NEAR(s.fiber_length_m * sin_a, 0.1 * std::sin(0.3), 1e-15);
  // dl_f/dt = (dl_f/dl_MT) dl_MT/dt, by central differences
  const double h = 1e-7;
  const double dldl = (muscleFiberState(p, l_MT + h, 0).fiber_length_m -
                       muscleFiberState(p, l_MT - h, 0).fiber_length_m) /
                      (2 * h);
  EXPECT_NEAR(s.fiber_speed_m_per_s, dldl * v_MT, 1e-8);
  EXPECT_NEAR(s.force_length, activeForceLength(s.fiber_length_m / 0.1), 1e-15);
  EXPECT_NEAR(s.force_velocity, forceVelocity(s.fiber_speed_m_per_s / (10 * 0.1)), 1e-15);
  EXPECT_NEAR(s.capacity_fraction, s.force_length * s.force_velocity * s.cos_pennation, 1e-15);
  EXPECT_LT(s.capacity_fraction, 0.5);  // shortening at ~0.19 v_max halves the force
}

TEST(MuscleCurves, CapacityHasAFloorAndNoPennationMeansCosOne) {
  MuscleCurveParams p;
  p.optimal_fiber_length_m = 0.1;
  p.tendon_slack_length_m = 0.2;
  const FiberState fast = muscleFiberState(p, 0.3, -5.0);  // faster than v_max: fv = 0
  EXPECT_DOUBLE_EQ(fast.force_velocity, 0.0);
  EXPECT_DOUBLE_EQ(fast.capacity_fraction, p.min_fraction);
  const FiberState at_opt = muscleFiberState(p, 0.3, 0.0);
  EXPECT_DOUBLE_EQ(at_opt.cos_pennation, 1.0);
  EXPECT_NEAR(at_opt.capacity_fraction, 1.0, 1e-15);
  const FiberState slack = muscleFiberState(p, 0.15, 0.0);  // shorter than the tendon
  EXPECT_DOUBLE_EQ(slack.fiber_length_m, 0.0);
  EXPECT_DOUBLE_EQ(slack.capacity_fraction, std::max(p.min_fraction, activeForceLength(0.0)));
}

}  // namespace muscle_curves_test
}  // namespace somato
