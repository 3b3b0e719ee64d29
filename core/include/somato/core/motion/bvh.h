// somato/core/motion/bvh.h -- BVH (Biovision hierarchy) motion files: reader and forward
// kinematics.
//
// A BVH file holds a HIERARCHY (ROOT/JOINT blocks with OFFSET, CHANNELS and End Site) and
// a MOTION section (Frames:, Frame Time:, one row of channel values per frame, in the order
// the channels are declared while walking the hierarchy depth first).
//
// Conventions (docs/motion-capture.md): rotations are in degrees in the file; a joint's
// local rotation is the product of its rotation channels in the order listed,
// R_PJ = R_axis1(a1) R_axis2(a2) R_axis3(a3) (so "Zrotation Xrotation Yrotation" gives
// Rz Rx Ry); a point p_J in the joint frame is p_P = t_PJ + R_PJ p_J in the parent, where
// t_PJ is the OFFSET, except for a joint with position channels, whose translation is the
// channel values (the OFFSET of such roots is the rest position and is not added).
// Lengths stay in the file's units (BVH does not say which).
#pragma once

#include <somato/core/model/diagnostics.h>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace somato {

/// One BVH channel.
enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

/// A joint of the hierarchy (End Sites are not joints; they are stored on their parent).
struct BvhJoint {
  std::string name;
  int parent = -1;                         ///< index into BvhFile::joints, -1 for a root
  Eigen::Vector3d offset;                  ///< OFFSET in the parent frame (file units)
  std::vector<BvhChannel> channels;        ///< in file order
  int first_channel = 0;                   ///< column of channels[0] in BvhFile::motion
  std::vector<Eigen::Vector3d> end_sites;  ///< End Site offsets in this joint's frame
};

/// A whole BVH file.
struct BvhFile {
  std::string path;
  std::vector<BvhJoint> joints;  ///< parent before child (file order)
  int channel_count = 0;
  double frame_time_s = 0;
  /// frames x channel_count: degrees for rotations, file units for positions.
  Eigen::MatrixXd motion;

  int frames() const { return static_cast<int>(motion.rows()); }
  int jointCount() const { return static_cast<int>(joints.size()); }
  /// Index of joint `name`, -1 if absent.
  int findJoint(const std::string& name) const;
};

/// Poses of every joint in one frame (sized by bvhPose; reuse it across frames).
struct BvhPose {
  std::vector<Eigen::Matrix3d> R_PJ;  ///< local rotation of each joint in its parent
  std::vector<Eigen::Vector3d> t_PJ;  ///< local translation (offset or position channels)
  std::vector<Eigen::Matrix3d> R_GJ;  ///< joint orientation in the global frame G
  std::vector<Eigen::Vector3d> p_GJ;  ///< joint origin in G (file units)
};

/// Reads a .bvh file. Throws InputError naming file:line for: missing file, unknown
/// keywords or channel names, unbalanced braces, a channel count that disagrees with the
/// names, missing MOTION/Frames/Frame Time, a frame row with the wrong number of values,
/// values that are not finite numbers, fewer rows than Frames says.
BvhFile readBvh(const std::string& path);
BvhFile parseBvh(const std::string& text, const std::string& file_label = "<string>");

/// Rotation matrix of a joint's rotation channels at `frame` (values in degrees), the
/// product in channel order; identity for a joint without rotation channels.
Eigen::Matrix3d bvhLocalRotation(const BvhFile& bvh, int joint, int frame);

/// Fills `pose` (resized on first use only) with every joint's local rotation and
/// translation and, by forward kinematics from the roots, global orientation and position
/// at `frame` (0 <= frame < bvh.frames(), else std::out_of_range).
void bvhPose(const BvhFile& bvh, int frame, BvhPose& pose);

/// Global position (file units) of End Site `site` of `joint` for a pose from bvhPose.
Eigen::Vector3d bvhEndSitePosition(const BvhFile& bvh, const BvhPose& pose, int joint,
                                   int site = 0);

}  // namespace somato
