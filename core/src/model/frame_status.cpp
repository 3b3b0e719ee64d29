// Frame outcome messages (see frame_status.h).
#include <somato/core/model/frame_status.h>

#include <sstream>

namespace somato {

std::string FrameStatus::str() const {
  std::ostringstream os;
  os << "frame " << frame << " (time " << time_s << " s): " << message;
  return os.str();
}

}  // namespace somato
