// plugin/src/system/reroot.h (internal) -- a model re-rooted at one of its bodies, shared by
// Simulation (simulation.cpp, SimulationOptions::fixed_body_as_root) and StaticSolver
// (statics.cpp). Not installed; not part of the public API.
#pragma once

#include <somato/core/model/model.h>

#include <Simbody.h>

#include <string>

namespace somato {
namespace detail {

/// The model re-rooted at `body`, welded to ground at X_G_body (the body frame's pose in
/// ground, m and rad):
///  - a Weld joint "<body>_to_ground" (underscores appended until the name is unused by a
///    joint or virtual link) from ground, parent frame X_G_body, comes first in `joints`;
///  - the joints on the body's path to ground are reversed: parent <-> child, parent_frame <->
///    child_frame, default pose inverted (R_MF = R_FM^T, p_MF = -R_FM^T p_FM, pin angle
///    negated); their coordinate `ranges` are cleared and their `joint_limits` entries are
///    dropped (both describe the forward rotation R_FM, not the reversed one);
///  - the old root's joint from ground on that path is removed;
///  - `fixed_bodies` is cleared. Bodies, virtual links, wires, cartilages, markers and the
///    limits of other joints are untouched (they name bodies or unchanged joints).
/// The result's joints keep their relative order after the weld. Throws std::logic_error if
/// a body on the path has no joint (an invalid model; validate() rejects it first).
Model rerootedModel(const Model& m, const std::string& body, const SimTK::Transform& X_G_body);

}  // namespace detail
}  // namespace somato
