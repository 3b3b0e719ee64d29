#include "system/reroot.h"

#include <somato/core/model/diagnostics.h>
#include <somato/plugin/system/convert.h>

#include <algorithm>
#include <stdexcept>
#include <vector>

namespace somato {
namespace detail {

Model rerootedModel(const Model& m, const std::string& body, const SimTK::Transform& X_G_body) {
  Model r = m;
  r.fixed_bodies.clear();
  std::vector<int> path;  // joints from `body` up to ground
  for (std::string b = body; b != "ground";) {
    int j = -1;
    for (size_t k = 0; k < m.joints.size(); ++k)
      if (m.joints[k].child == b) j = static_cast<int>(k);
    if (j < 0) throw std::logic_error("reroot: body '" + b + "' has no joint");
    path.push_back(j);
    b = m.joints[j].parent;
  }
  std::vector<char> drop(m.joints.size(), 0);
  drop[path.back()] = 1;  // the old root's joint to ground
  std::vector<std::string> reversed;
  for (size_t k = 0; k + 1 < path.size(); ++k) {
    Joint& J = r.joints[path[k]];
    if (J.type == JointType::Custom)  // its functions describe M in F, not the inverse
      throw InputError({Diagnostic{J.where.file, J.where.line, "joint", J.name,
                                   "custom joints cannot be reversed to fix body '" + body +
                                       "' to ground (the joint lies between it and the root)"}});
    std::swap(J.parent, J.child);
    std::swap(J.parent_frame, J.child_frame);
    const Mat3 R = rotationFromVector(J.default_rotation_rad);  // R_FM
    J.default_rotation_rad = -J.default_rotation_rad;           // R_MF = R_FM^T
    J.default_position_m = -(R.transpose() * J.default_position_m);
    J.default_angle_rad = -J.default_angle_rad;  // pin: the axis is the same in F and M
    J.ranges.clear();
    reversed.push_back(J.name);
  }
  // A limit on a reversed joint would describe the inverse rotation: drop it with the ranges.
  r.joint_limits.erase(std::remove_if(r.joint_limits.begin(), r.joint_limits.end(),
                                      [&](const JointLimit& L) {
                                        return std::find(reversed.begin(), reversed.end(),
                                                         L.joint) != reversed.end();
                                      }),
                       r.joint_limits.end());
  Joint weld;
  weld.type = JointType::Weld;
  weld.parent = "ground";
  weld.child = body;
  weld.parent_frame.position_m = toEigen(X_G_body.p());
  weld.parent_frame.rotation_rad = vectorFromRotation(toEigen(X_G_body.R()));
  weld.name = body + "_to_ground";
  while (r.findJoint(weld.name) >= 0 || r.findVirtualLink(weld.name) >= 0) weld.name += "_";
  std::vector<Joint> joints = {weld};
  for (size_t k = 0; k < r.joints.size(); ++k)
    if (!drop[k]) joints.push_back(r.joints[k]);
  r.joints = std::move(joints);
  return r;
}

}  // namespace detail
}  // namespace somato
