// Internal: numbers in messages (times, tensions) with 9 significant digits.
#pragma once

#include <somato/core/io/text.h>

#include <string>

namespace somato {

inline std::string timeText(double t) { return text::significantNumber(t, 9); }

}  // namespace somato
