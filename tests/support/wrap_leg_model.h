// The two-pin leg the wrapping tests share: ground -> pin "knee" (about Z at the origin) ->
// "shank" -> pin "ankle" (about X, at (0, -0.4, 0) in the shank) -> "foot" (2 kg each, SI
// units), and a wrapping-surface builder.
#pragma once

#include <somato/core/model/model.h>

#include <string>

namespace somato::test {

/// The leg without wires or surfaces.
Model wrapLegModel();

/// A wrapping surface on `body` at pose (pos, rot: rotation vector, rad) in the body frame.
WrapSurface wrapSurface(const std::string& name, const std::string& body, WrapSurface::Shape shape,
                        const Vec3& dimensions_m, const Vec3& pos_m,
                        const Vec3& rot_rad = Vec3::Zero(), const std::string& quadrant = "all");

}  // namespace somato::test
