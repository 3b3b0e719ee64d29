// somato/core/model/failure_load.h -- the load at which a passive or active tissue fails, per
// path (wire or cartilage), for flagging results beyond it.
//
// Precedence: the element's `failure_load` (Wire::failure_load_N, Cartilage::failure_load_N),
// else its kind's `<defaults kind="..." failure_load=...>` (KindDefaults::failure_load_N), else
// the built-in literature default of the kind below. Wires fail in tension (the value bounds
// T > 0); a cartilage fails in compression (the value bounds -T, the compressive force
// magnitude, while it pushes, T < 0).
//
// Built-in defaults (docs/model-format.md, "Failure loads", gives the sources):
//   muscle    kFailureMuscleRatio x max_isometric_force (1.8: the force plateau of a muscle
//             stretched while active, Katz 1939 J Physiol 96:45; strain injury happens in such
//             eccentric contractions); +inf for a muscle without max_isometric_force.
//   tendon    kFailureTendonRatio x the maximal force of the muscles it carries (3: ultimate
//             tensile stress of tendon ~100 MPa against <= 30 MPa at the muscle's maximal
//             force, Ker, Alexander & Bennett 1988 J Zool 216:309): a tendon with a point on a
//             virtual link carries the muscles that have a point on that link (their forces
//             summed; the largest sum over its links); else the muscle it is coupled to
//             (Wire::muscle), if that has max_isometric_force; otherwise kFailureTendonN.
//   ligament  kFailureLigamentN (1000 N: the order of the failure loads of human ligaments,
//             150-500 N spinal, Myklebust et al. 1988 Spine 13:526; 750-2200 N at the knee,
//             Woo et al. 1991, Race & Amis 1994, Sugita & Amis 2001).
//   cartilage kFailureCartilageStressPa x contact_area (3.5 MPa: compressive strength of
//             lumbar motion segments, 5-10 kN over 15-20 cm^2 endplates, Brinckmann, Biggemann
//             & Hilweg 1989 Clin Biomech 4 Suppl 2:S1; meant for intervertebral joints --
//             synovial joints should carry their own value).
#pragma once

#include <somato/core/model/model.h>

namespace somato {

constexpr double kFailureMuscleRatio = 1.8;           ///< x max_isometric_force (muscle)
constexpr double kFailureTendonRatio = 3.0;           ///< x the force of the muscles carried
constexpr double kFailureTendonN = 4000.0;            ///< tendon carrying no muscle (N)
constexpr double kFailureLigamentN = 1000.0;          ///< ligament (N)
constexpr double kFailureCartilageStressPa = 3.5e6;   ///< cartilage: x contact area (Pa)

/// Failure load (N, > 0, possibly +inf) of path `path` of `model`: index in J's row order,
/// 0 .. wires.size() - 1 the wires, then the cartilages. For a cartilage, the compressive force
/// magnitude. Throws std::out_of_range for an index outside [0, wires + cartilages).
double failureLoadN(const Model& model, int path);

}  // namespace somato
