// somato/core/model/joint_limit.h -- anatomical joint limits in joint angles (JointLimit, model.h):
// Cardan/Euler angles of a ball joint's rotation, the range of each angle (fixed, or coupled
// to another angle by a piecewise-linear function), excess and clamping.
//
// Notation: R = R_FM, the rotation of the joint's child frame M in its parent frame F. For a
// sequence "abc" of axes (X, Y, Z), R = Rot(a, q1) Rot(b, q2) Rot(c, q3) (body-fixed,
// intrinsic). Radians throughout. Example (the knee in Grood & Suntay's JCS, human53 axes):
//
//     JointLimit k;  k.joint = "knee_r";  k.sequence = "ZXY";
//     k.ranges = {{0, "flexion", -140 * deg, 5 * deg}};
//     k.couplings = {{2, 0, {-90 * deg, 0}, {-25 * deg, -5 * deg}, {35 * deg, 5 * deg}}};
//     const JointAngles q = jointAngles(k, R_FM);          // q[0] = flexion (negative)
//     const Vec3 e = jointLimitExcess(k, q);               // > 0 where outside
#pragma once

#include <somato/core/model/model.h>

#include <string>
#include <vector>

namespace somato {

using JointAngles = Vec3;  ///< (q1, q2, q3) of a JointLimit's sequence, rad

/// Axis indices (0 = X, 1 = Y, 2 = Z) of a sequence such as "ZXY" or "YXY"; false (and `why`
/// says what is wrong) unless it is three of X, Y, Z (case-insensitive) with consecutive
/// axes different and, if the first and last are equal, an Euler sequence.
bool parseAngleSequence(const std::string& sequence, int axes[3], std::string* why);

/// R = Rot(a1, q1) Rot(a2, q2) Rot(a3, q3) for the sequence's axes (sequence must be valid).
Mat3 rotationFromAngles(const std::string& sequence, const JointAngles& q_rad);

/// The angles of a rotation matrix in a sequence: q1, q3 in (-pi, pi]; q2 in [-pi/2, pi/2]
/// (Cardan) or [0, pi] (Euler). At the singular q2 (Cardan +-pi/2, Euler 0 or pi) q3 = 0 and
/// q1 takes the whole rotation about the aligned axes.
JointAngles anglesFromRotation(const std::string& sequence, const Mat3& R);

/// anglesFromRotation for the limit's sequence.
JointAngles jointAngles(const JointLimit& limit, const Mat3& R_FM);

/// The range [lo, hi] of every angle at angles q: the fixed range intersected with every
/// coupled range evaluated at q (piecewise-linear in the `by` angle, constant beyond the first
/// and last knots). Angles without any limit get (-inf, +inf). `limited[k]` tells whether
/// angle k has any limit. If the intersection is empty, lo = hi = its midpoint.
void jointAngleRanges(const JointLimit& limit, const JointAngles& q, JointAngles* lo,
                      JointAngles* hi, bool limited[3] = nullptr);

/// How far each angle is outside its range at q (rad, >= 0; 0 inside).
Vec3 jointLimitExcess(const JointLimit& limit, const JointAngles& q);

/// The angles clamped into their ranges: first the angles other limits depend on (the `by`
/// angles), then the coupled ones against their ranges at the clamped values.
JointAngles clampJointAngles(const JointLimit& limit, const JointAngles& q);

/// Label of angle k: its `name` if the limit gives one, else "q1", "q2", "q3".
std::string jointAngleName(const JointLimit& limit, int k);

/// Problems of one limit against a model (messages, without the location): unknown joint or
/// not a ball joint, bad sequence, angle index out of 0..2, a second fixed range of an angle,
/// min > max or not finite, a coupling on itself, knots not strictly increasing or
/// min > max at a knot. Used by validate() (model_xml.h).
std::vector<std::string> checkJointLimit(const JointLimit& limit, const Model& model);

/// The limit of the mirror-image joint (reflection Z -> -Z, as mirror.h): rotations about X
/// and Y change sign, about Z they keep it; ranges and knots change accordingly.
JointLimit mirrorJointLimit(const JointLimit& limit, const std::string& mirrored_joint);

}  // namespace somato
