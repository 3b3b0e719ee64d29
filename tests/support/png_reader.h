// A minimal PNG reader for somato's own encoder's output (tools/picture/picture.h: 8-bit RGB,
// stored deflate blocks, filter 0), independent of it: chunk CRCs checked bitwise, the zlib
// Adler-32 recomputed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace somato::test {

/// Decodes PNG file bytes into width, height and RGB bytes (row-major, 3 per pixel). Returns
/// false with the reason in `why` (signature, truncated, CRC, not stored, Adler-32, size,
/// filter).
bool decodePng(const std::string& png, int& w, int& h, std::vector<std::uint8_t>& rgb,
               std::string& why);

}  // namespace somato::test
