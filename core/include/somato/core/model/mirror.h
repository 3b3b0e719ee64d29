// somato/core/model/mirror.h -- left/right mirroring of model elements and whole models.
//
// ISB frames: X anterior, Y superior, Z to the right, so the sagittal-plane reflection is
// S = diag(1, 1, -1) (z -> -z) in every body frame (all body frames are aligned with the
// world at the neutral pose, so the same S applies in each of them). Quantities transform as
//   point / position / COM      p -> S p                     = ( x,  y, -z)
//   rotation R                  R -> S R S; rotation vector  = (-rx, -ry, rz)
//   inertia                     I -> S I S                   (Ixz, Iyz change sign)
//   pin axis a (angle kept)     a -> -S a                    = (-ax, -ay, az)
//   ranges of rx, ry, pz        [lo, hi] -> [-hi, -lo]; ranges of rz, px, py, angle kept
// so that a mirrored model at the mirrored pose (rx, ry, rz) -> (-rx, -ry, rz),
// (px, py, pz) -> (px, py, -pz), angle -> angle has exactly the same wire lengths, and its
// J column for a DOF wx, wy or vz changes sign (wz, vx, vy, angle keep theirs).
// Negation is exact in floating point, so mirroring twice gives back the input bit for bit.
//
// Names: an element (body, bone, joint, virtual link, wire, cartilage, and every name an
// element refers to) whose name ends in `from` gets `to` instead and vice versa ("_r" <->
// "_l"); markers swap a name prefix instead (Plug-in-Gait: "R" <-> "L").
#pragma once

#include <somato/core/model/model.h>

#include <string>

namespace somato {

/// The name rules of a mirror.
struct MirrorNames {
  std::string from = "_r";        ///< element name suffix of one side
  std::string to = "_l";          ///< element name suffix of the other side
  std::string marker_from = "R";  ///< marker name prefix of one side
  std::string marker_to = "L";    ///< marker name prefix of the other side
};

/// Geometric kernels (see the table above).
Vec3 mirrorPoint(const Vec3& p_m);
Vec3 mirrorRotationVector(const Vec3& r_rad);
Vec3 mirrorPinAxis(const Vec3& axis);
Mat3 mirrorInertia(const Mat3& I_kgm2);
FramePose mirrorFramePose(const FramePose& X);
/// Mirrored range of one pose coordinate (rx, ry, pz flip sign and swap bounds).
CoordinateRange mirrorRange(const CoordinateRange& range);

/// `name` with the suffix `from` replaced by `to` or `to` by `from`; unchanged otherwise.
std::string mirrorName(const std::string& name, const MirrorNames& names);
/// Marker name with the prefix `marker_from` replaced by `marker_to` or back.
std::string mirrorMarkerName(const std::string& name, const MirrorNames& names);
/// True if `name` ends with `suffix` (and is longer than it).
bool hasSuffix(const std::string& name, const std::string& suffix);

/// Mirrored copies of single elements: geometry reflected, own and referenced names swapped
/// (mirrorName), `where` kept (so problems still point at the source of the original).
Body mirrorBody(const Body& b, const MirrorNames& names);
Joint mirrorJoint(const Joint& j, const MirrorNames& names);
VirtualLink mirrorVirtualLink(const VirtualLink& v, const MirrorNames& names);
Wire mirrorWire(const Wire& w, const MirrorNames& names);
Cartilage mirrorCartilage(const Cartilage& c, const MirrorNames& names);
/// The marker's name swaps its prefix (mirrorMarkerName); its body swaps its suffix.
Marker mirrorMarker(const Marker& m, const MirrorNames& names);
/// The contact point's name and body swap their suffixes (mirrorName); position reflected.
ContactPoint mirrorContactPoint(const ContactPoint& p, const MirrorNames& names);

/// The limit of the mirror-image joint: mirrorJointLimit (joint_limit.h) with the joint's
/// name swapped. A limit whose sequence is not valid only gets the name swapped (its angles
/// have no defined mirror image; validate() reports the sequence at `where`).
JointLimit mirrorLimit(const JointLimit& limit, const MirrorNames& names);

/// The whole model reflected: every element in place (same order), names swapped, gravity
/// reflected, every anatomical joint limit mirrored (mirrorLimit). mirrorModel(mirrorModel(m))
/// == m exactly.
Model mirrorModel(const Model& model, const MirrorNames& names = {});

/// Regenerates one side from the other: removes every body, joint, virtual link, wire and
/// cartilage whose name ends in `to`, every marker on a body whose name ends in `to` and
/// every joint limit of a joint whose name ends in `to`, then appends (each kind after its
/// own list) the mirrored copies, in order, of every element whose name ends in `from`, of
/// every marker on a body whose name ends in `from` and of every joint limit (mirrorLimit)
/// of a joint whose name ends in `from` (not of one with an invalid sequence, which
/// validate() reports). Contact points follow the markers' rule (by their body's suffix).
/// Midline elements stay as they are. On a model whose `to` side was made this way, the
/// result equals the input.
Model mirrorSide(const Model& model, const MirrorNames& names = {});

}  // namespace somato
