// somato/core/model/frame_status.h -- the outcome of one frame of an analysis (inverse dynamics,
// force distribution): a code and a message naming the frame.
#pragma once

#include <somato/core/distribution/force_distribution.h>

#include <string>

namespace somato {

/// How a frame ended. The integer values are the `status` column of the metrics tables
/// (`somato distribute`'s metrics.sto): 0-5 are the force distribution's DistributionStatus,
/// 6 a frame that failed before the distribution.
enum class FrameCode {
  Solved = 0,                 ///< the stage produced its results
  Infeasible = 1,             ///< DistributionStatus::Infeasible
  IterationLimit = 2,         ///< DistributionStatus::IterationLimit
  InvalidInput = 3,           ///< DistributionStatus::InvalidInput
  NumericalFailure = 4,       ///< DistributionStatus::NumericalFailure
  Unsupported = 5,            ///< DistributionStatus::Unsupported
  InverseDynamicsFailed = 6,  ///< the frame's inverse dynamics threw: no tau_G, no tensions
};
/// The code of a distribution outcome (same integer value).
FrameCode frameCode(DistributionStatus status);
/// "solved", "infeasible", ... (as toString(DistributionStatus)), "inverse-dynamics-failed".
const char* toString(FrameCode code);

/// The outcome of one frame. A frame is good when `message` is empty; a frame may keep the
/// code Solved and still carry a message (e.g. its virtual links did not balance: the
/// tensions exist but belong to the last iterate's pose).
struct FrameStatus {
  int frame = -1;     ///< frame index in the motion (0-based)
  double time_s = 0;  ///< the frame's time (s)
  FrameCode code = FrameCode::Solved;
  std::string message;  ///< empty, or everything that went wrong in this frame
  bool ok() const { return message.empty(); }
  /// "frame <frame> (time <time_s> s): <message>" (time with 6 significant digits).
  std::string str() const;
};

}  // namespace somato
