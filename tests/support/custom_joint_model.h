// A small leg on custom joints (OpenSim CustomJoints), built in code for the tests of
// core/model/custom_joint.h and of every consumer of custom joints.
#pragma once

#include <somato/core/model/model.h>

namespace somato::test {

/// ground -> pelvis (weld) -> thigh ("hip": 2 coordinates hip_flex, hip_add; rotation 3 and
/// the translations along degenerate axes that resolveCustomJoint replaces) -> shank ("knee":
/// rotation about Z by knee_angle, x and y translations SIMM splines of knee_angle, as
/// gait2392's knee) -> foot ("ankle": rotation about a tilted axis by a polynomial of
/// ankle_angle and about X by a natural cubic spline of it, a translation linear in it).
/// knee_angle is clamped to [-2.0, 0.1] rad. Markers on every moving body; wires across
/// the joints.
Model customLegModel();

/// One body hanging from ground on a 1-coordinate custom joint "knee" (coordinate "q":
/// rotation about Z by q, translations x, y SIMM splines of q); COM at (0, -0.4, 0) in the body.
Model customPendulumModel();

}  // namespace somato::test
