// The hanging test model shared by the simulation and statics tests.
#pragma once

#include <somato/core/model/model.h>

namespace somato::test {

/// A "head" (free joint from ground, welded by <fixed>) and a "trunk" (10 kg) hanging from it
/// by eight ligaments (2e4 N/m, 1500 N s/m; four splayed, four crossed, so that swinging and
/// twisting stretch them and the dampers act) and a disc (cartilage, 5e3 N/m); damped so that
/// it settles. SI units.
Model hangingModel();

}  // namespace somato::test
