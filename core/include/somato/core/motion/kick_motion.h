// somato/core/motion/kick_motion.h -- an authored right-foot instep kick of human53 (the built-in
// default motion of `somato motion kick`; docs/default-motion.md).
//
// The motion is authored from key poses, not copied from data. Frames (model M, ISB): X
// anterior = the kick's direction, Y up, Z right, floor at Y = 0. Channels:
//   * joint-angle channels: for a ball joint the angles (q1, q2, q3) of the sequence "ZXY",
//     R_FM = Rot(Z, q1) Rot(X, q2) Rot(Y, q3) (human53: q1 flexion/extension, q2 ab/adduction,
//     q3 axial rotation), for a pin joint its angle; rad;
//   * the pelvis's world pose: position (m) and yaw, tilt, obliquity (R = Ry Rz Rx, rad);
//   * the feet's world poses while they are planted or stepping (foot origin = ankle centre,
//     yaw about Y; the sole flat);
// each a C2 curve through its keys: quintic Hermite segments with the value, rate and second
// derivative of every key (a rate left open is the Fritsch-Butland estimate, zero at
// an extremum; second derivatives are zero unless given).
//
// A leg whose foot is on the floor (planted or stepping) is solved from the foot's pose and
// the pelvis's by a closed-form leg inverse kinematics: the knee flexion from the hip-ankle
// distance (thigh and shank lengths of the model), the thigh along that line turned so that
// the knee points along the foot (no swivel freedom left), the ankle from the foot's
// orientation. So the contact points of a planted foot stay exactly where they were put
// (floor height 0, no sliding). The kicking leg swings on joint-angle keys between toe-off and
// landing; its first and last swing keys are the inverse-kinematics angles, rates and second
// derivatives at those instants, so the switch is C2.
//
// Speeds u are central differences of the continuous motion (step 1e-5 s): ball and free
// w_FM = log(R_FM(t+h) R_FM(t-h)^T) / (2h), translations and pins (q(t+h) - q(t-h)) / (2h);
// error O(h^2), below 1e-5 rad/s here. Virtual links keep their default pose (speed 0).
//
// Requires human53's joints (the free joint pelvis to ground; hip_*, knee_*, ankle_* as ball
// joints with unrotated frames and a straight leg along -Y at the default pose; L5_S1 ... T1_T2
// with ranges; C1_C2, atlantooccipital, glenohumeral_*, elbow_*); authorKick throws
// std::invalid_argument naming what is missing or different otherwise.
//
// Example:
//   const Topology topo = buildTopology(model);
//   const KickMotion kick = authorKick(model, topo, KickOptions{});   // 100 Hz, 2.8 s
//   // kick.motion.coordinates: frames x ncoord; kick.phases.contact_s = 1.68
#pragma once

#include <somato/core/model/model.h>
#include <somato/core/model/topology.h>
#include <somato/core/motion/marker_synthesis.h>  // MarkerGap
#include <somato/core/motion/synthetic_motion.h>  // SampledMotion

#include <string>
#include <vector>

namespace somato {

/// Options of the authored kick.
struct KickOptions {
  double rate_Hz = 100;  ///< sampling rate (Hz, > 0); frames at t_f = f / rate_Hz
};

/// The instants of the kick (s). The left (support) foot is in the air in
/// [left_off_s, left_on_s], the right (kicking) foot in [right_off_s, right_on_s]; single
/// support on the left foot is [right_off_s, right_on_s].
struct KickPhases {
  double left_off_s = 0.35;   ///< approach step: the left foot lifts off
  double left_on_s = 0.85;    ///< the left foot is planted beside the ball
  double right_off_s = 1.05;  ///< toe-off of the kicking foot
  double backswing_s = 1.48;  ///< largest hip extension of the kicking leg
  double contact_s = 1.68;    ///< ball contact (60 % of the motion)
  double right_on_s = 2.35;   ///< the kicking foot lands in front
  double end_s = 2.8;         ///< last frame
};

/// A sampled kick.
struct KickMotion {
  SampledMotion motion;  ///< time, pose coordinates (rad, m), generalized speeds (rad/s, m/s)
  KickPhases phases;
};

/// The authored kick of `model` (human53; `topology` = buildTopology(model)) sampled at
/// options.rate_Hz from 0 to phases.end_s. Throws std::invalid_argument for a rate that is
/// not > 0 and for a model without human53's joints and bodies (message names them).
KickMotion authorKick(const Model& model, const Topology& topology, const KickOptions& options);

/// The occlusions of the kick's synthesised markers (Plug-in-Gait labels): the ball hides the
/// right toe at contact (RTOE, 1.62 s, 0.08 s), the swinging right leg the left knee's marker in
/// the backswing (LKNE, 1.30 s, 0.12 s), the trunk the left wrist in the
/// follow-through (LWRB, 1.90 s, 0.15 s). At 100 Hz: 8, 12 and 15 frames.
std::vector<MarkerGap> kickMarkerGaps();

}  // namespace somato
