// Frame outcome codes and messages (see frame_status.h).
#include <somato/core/model/frame_status.h>

#include <sstream>

namespace somato {

FrameCode frameCode(DistributionStatus status) {
  return static_cast<FrameCode>(static_cast<int>(status));
}

const char* toString(FrameCode code) {
  if (code == FrameCode::InverseDynamicsFailed) return "inverse-dynamics-failed";
  return toString(static_cast<DistributionStatus>(static_cast<int>(code)));
}

std::string FrameStatus::str() const {
  std::ostringstream os;
  os << "frame " << frame << " (time " << time_s << " s): " << message;
  return os.str();
}

}  // namespace somato
