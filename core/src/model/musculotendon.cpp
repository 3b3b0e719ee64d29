#include <somato/core/model/musculotendon.h>

namespace somato {

std::vector<MusculotendonUnit> musculotendonUnits(const Model& model) {
  std::vector<MusculotendonUnit> units;
  for (size_t i = 0; i < model.wires.size(); ++i) {
    if (model.wires[i].kind != WireKind::Muscle) continue;
    MusculotendonUnit u;
    u.muscle = static_cast<int>(i);
    u.wires.push_back(u.muscle);
    for (size_t t = 0; t < model.wires.size(); ++t)
      if (model.wires[t].kind == WireKind::Tendon && model.wires[t].muscle == model.wires[i].name)
        u.wires.push_back(static_cast<int>(t));
    units.push_back(std::move(u));
  }
  return units;
}

}  // namespace somato
