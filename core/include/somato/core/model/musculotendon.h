// somato/core/model/musculotendon.h -- the musculotendon units of a model.
//
// A muscle's fibres and spindles follow the length of its musculotendon unit, not of its muscle
// wire alone: a distal muscle wire may end at a bone point where a coupled tendon goes on
// (human53's tibialis posterior), so the muscle wire keeps its length while the joint the
// tendon crosses moves. The unit of a muscle wire m is m plus every tendon t with
// `t.muscle == m.name` (Wire::muscle); its length is the sum of their lengths,
//     l_MT = l_m + sum_t l_t   (m),   and its lengthening speed  dl_MT/dt = sum of theirs (m/s).
// Users: `somato kinematics` (units.sto, unit_speeds.sto), scaleModel (the unit's ratio
// scales the fibre and tendon slack lengths) and the analysis's force-length-velocity option
// (the fibre follows the unit). Documented in docs/coordinates.md.
#pragma once

#include <somato/core/model/model.h>

#include <vector>

namespace somato {

/// A musculotendon unit: a muscle wire and the tendons in series with it.
struct MusculotendonUnit {
  int muscle = -1;         ///< index of the muscle wire in Model::wires (names the unit)
  std::vector<int> wires;  ///< the muscle wire first, then its tendons in file order
};

/// One unit per muscle wire (WireKind::Muscle), in file order: the muscle wire and every
/// tendon whose `muscle` names it. Indices are Model::wires' (= rows of the length Jacobian).
std::vector<MusculotendonUnit> musculotendonUnits(const Model& model);

}  // namespace somato
