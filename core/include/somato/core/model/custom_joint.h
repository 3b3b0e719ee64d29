// somato/core/model/custom_joint.h -- the spatial transform of a custom joint (OpenSim's
// CustomJoint, Simbody's MobilizedBody::FunctionBased), resolved for evaluation.
//
// Notation as in model.h: F is the parent joint frame, M the child joint frame. With the six
// transform axes a_1..a_3 (rotations) and t_1..t_3 (translations), unit, given in F, and
// f_k = the axis's function of its coordinate (a constant for an axis without one):
//   R_FM = Rot(a_1, f_1) Rot(a_2, f_2) Rot(a_3, f_3)    (body-fixed: a_2 turns with f_1, ...)
//   p_FM = f_4 t_1 + f_5 t_2 + f_6 t_3                  (all in F)
// exactly as Simbody's FunctionBased mobilizer computes them. Its generalized coordinates are
// the joint's coordinates in order (q = coordinate value) and its speeds u = dq/dt, so the
// twist of coordinate i (the motion of M in F per unit u_i, expressed in F) is
//   w_i = sum_k df_k/dq_i W_k      W_1 = a_1, W_2 = Rot(a_1, f_1) a_2,
//                                  W_3 = Rot(a_1, f_1) Rot(a_2, f_2) a_3
//   v_i = sum_k df_{3+k}/dq_i t_k  (velocity of M's origin in F)
//
// Axes: Simbody requires the three rotation axes pairwise non-parallel, and so the three
// translation axes. OpenSim writes CustomJoints whose unused axes are arbitrary (e.g. all
// along Z) and fixes them when it reads old files (SpatialTransform::constructIndependentAxes:
// the unset axes become cross products of the set ones). resolveCustomJoint does the same for
// every axis that cannot move and is at zero (no coordinate, a constant 0 function): such an
// axis contributes the identity whatever its direction, so it is replaced -- by the cross
// product of the two other axes, or by the coordinate axis least aligned with the one other
// axis made orthogonal to it -- without changing the joint's motion. Parallel axes that move
// or have a non-zero constant are an error.
#pragma once

#include <somato/core/model/model.h>

#include <array>

namespace somato {

/// A custom joint's transform axes ready for evaluation.
struct CustomJointMap {
  /// Unit axes in F: 0..2 rotations, 3..5 translations (made pairwise non-parallel).
  std::array<Vec3, 6> axis;
  /// Per axis: index into Joint::coordinates, or -1 (the function is evaluated at 0).
  std::array<int, 6> coordinate{{-1, -1, -1, -1, -1, -1}};
  std::array<ScalarFunction, 6> function;
  int ncoord = 0;  ///< number of coordinates (generalized speeds), 0..6
};

/// Smallest |a x b| of two unit axes that counts as non-parallel.
constexpr double kCustomAxisParallelTolerance = 1e-4;

/// Resolves and checks a custom joint. Throws InputError (the joint's file:line) naming the
/// joint and what is wrong: more than 6 coordinates, an empty or repeated coordinate name, an
/// axis naming a coordinate the joint does not have, a coordinate that moves no axis, a zero
/// or non-finite axis, parallel axes that cannot be replaced (see the header comment), a
/// coordinate range with min > max or a default outside it.
CustomJointMap resolveCustomJoint(const Joint& joint);

/// X_FM at the coordinates q (size map.ncoord; rad or m).
void customJointTransform(const CustomJointMap& map, const double* q, Mat3& R_FM, Vec3& p_FM_m);

/// The twists of the coordinates at q: w_F[i] (rad per unit u_i) and v_F[i] (m per unit u_i,
/// the velocity of M's origin), in F, for i < map.ncoord.
void customJointTwists(const CustomJointMap& map, const double* q, Vec3* w_F, Vec3* v_F);

}  // namespace somato
