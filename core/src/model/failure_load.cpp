// Failure loads per path (see failure_load.h).
#include <somato/core/model/failure_load.h>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace somato {

namespace {
// Sum of the maximal forces (N) of the muscles with a point on virtual link `link` (0 if none).
double muscleForceIntoLinkN(const Model& model, const std::string& link) {
  double sum_N = 0;
  for (const Wire& m : model.wires) {
    if (m.kind != WireKind::Muscle || !m.max_isometric_force_N) continue;
    for (const AttachmentPoint& p : m.points)
      if (p.body == link) {
        sum_N += *m.max_isometric_force_N;
        break;
      }
  }
  return sum_N;
}
}  // namespace

double failureLoadN(const Model& model, int path) {
  const int n_wires = static_cast<int>(model.wires.size());
  const int n_paths = n_wires + static_cast<int>(model.cartilages.size());
  if (path < 0 || path >= n_paths)
    throw std::out_of_range("failureLoadN: path " + std::to_string(path) + " outside [0, " +
                            std::to_string(n_paths) + ")");
  if (path >= n_wires) {
    const Cartilage& c = model.cartilages[path - n_wires];
    if (c.failure_load_N) return *c.failure_load_N;
    if (model.cartilage_defaults.failure_load_N) return *model.cartilage_defaults.failure_load_N;
    return kFailureCartilageStressPa * c.contact_area_m2;
  }
  const Wire& w = model.wires[path];
  if (w.failure_load_N) return *w.failure_load_N;
  switch (w.kind) {
    case WireKind::Muscle:
      if (model.muscle_defaults.failure_load_N) return *model.muscle_defaults.failure_load_N;
      return w.max_isometric_force_N ? kFailureMuscleRatio * *w.max_isometric_force_N
                                     : std::numeric_limits<double>::infinity();
    case WireKind::Tendon: {
      if (model.tendon_defaults.failure_load_N) return *model.tendon_defaults.failure_load_N;
      double into_link_N = 0;  // the muscles that meet at a virtual link the tendon leaves
      for (const AttachmentPoint& p : w.points)
        if (model.findVirtualLink(p.body) >= 0)
          into_link_N = std::max(into_link_N, muscleForceIntoLinkN(model, p.body));
      if (into_link_N > 0) return kFailureTendonRatio * into_link_N;
      const int m = w.muscle.empty() ? -1 : model.findWire(w.muscle);
      if (m >= 0 && model.wires[m].max_isometric_force_N)
        return kFailureTendonRatio * *model.wires[m].max_isometric_force_N;
      return kFailureTendonN;
    }
    case WireKind::Ligament:
      if (model.ligament_defaults.failure_load_N) return *model.ligament_defaults.failure_load_N;
      return kFailureLigamentN;
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace somato
