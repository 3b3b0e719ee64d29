// somato/core/io/mjcf_export.h -- export a model to MuJoCo's MJCF, for independent checks.
//
// Mapping: each link becomes a nested <body> whose frame is the link's child joint frame M
// (so MuJoCo's joint sits at the body origin); free/ball -> joint type="free"/"ball" (or,
// where MuJoCo forbids a nested free joint, three slides + a ball), pin -> hinge with the
// model's axis, weld -> no joint; virtual links get a tiny mass (MuJoCo rejects massless
// moving bodies) -- irrelevant for kinematics. Wires and cartilages become spatial tendons
// through sites, one site per point, in model order. See docs/mjcf-export.md for the qpos /
// qvel correspondence with somato's pose coordinates and speeds.
#pragma once

#include <somato/core/model/model.h>

#include <string>

namespace somato {

struct MjcfOptions {
  double virtual_link_mass_kg = 1e-6;  ///< MuJoCo needs mass > 0 on moving bodies
  bool include_geometry = true;        ///< export display geometry as geoms (contype 0)
};

/// The MJCF text of a (validated) model.
std::string exportMjcf(const Model& model, const MjcfOptions& options = {});

}  // namespace somato
