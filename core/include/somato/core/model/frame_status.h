// somato/core/model/frame_status.h -- the outcome of one frame of an analysis (inverse dynamics,
// force distribution): a Status and the frame it belongs to.
#pragma once

#include <somato/core/model/status.h>

#include <string>

namespace somato {

/// The outcome of one frame: the Status of the stage that decided it (the force
/// distribution's, or InverseDynamicsFailed when the frame failed before it) with every
/// message of the frame. The code is the `status` column of the metrics tables. A frame is
/// good when ok(); it may keep the code Ok and still carry a message (e.g. its virtual links
/// did not balance: the tensions exist but belong to the last iterate's pose).
struct FrameStatus : Status {
  int frame = -1;     ///< frame index in the motion (0-based)
  double time_s = 0;  ///< the frame's time (s)
  /// "frame <frame> (time <time_s> s): <message>" (time with 6 significant digits).
  std::string str() const;
};

}  // namespace somato
