// A minimal PNG reader for the tests (png_reader.h).
#include "png_reader.h"

namespace somato::test {

namespace {

std::uint32_t be32(const std::string& s, size_t at) {
  return (std::uint32_t(std::uint8_t(s[at])) << 24) |
         (std::uint32_t(std::uint8_t(s[at + 1])) << 16) |
         (std::uint32_t(std::uint8_t(s[at + 2])) << 8) | std::uint32_t(std::uint8_t(s[at + 3]));
}

}  // namespace

bool decodePng(const std::string& png, int& w, int& h, std::vector<std::uint8_t>& rgb,
               std::string& why) {
  auto crc = [](const std::string& s) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (char ch : s) {
      c ^= std::uint8_t(ch);
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
  };
  if (png.size() < 8 || png.compare(0, 8, std::string("\x89PNG\r\n\x1a\n", 8)) != 0)
    return why = "signature", false;
  std::string idat;
  for (size_t at = 8; at < png.size();) {
    const std::uint32_t len = be32(png, at);
    if (at + 12 + len > png.size()) return why = "truncated", false;
    if (crc(png.substr(at + 4, 4 + len)) != be32(png, at + 8 + len)) return why = "CRC", false;
    const std::string type = png.substr(at + 4, 4), data = png.substr(at + 8, len);
    if (type == "IHDR") w = int(be32(data, 0)), h = int(be32(data, 4));
    if (type == "IDAT") idat += data;
    at += 12 + len;
  }
  std::string raw;
  size_t p = 2;
  for (bool final = false; !final;) {
    final = idat[p] & 1;
    if ((std::uint8_t(idat[p]) >> 1) != 0) return why = "not stored", false;
    const unsigned len = std::uint8_t(idat[p + 1]) | (std::uint8_t(idat[p + 2]) << 8);
    raw += idat.substr(p + 5, len);
    p += 5 + len;
  }
  std::uint64_t a = 1, b = 0;
  for (char ch : raw) a = (a + std::uint8_t(ch)) % 65521, b = (b + a) % 65521;
  if (((b << 16) | a) != be32(idat, p)) return why = "Adler-32", false;
  const size_t stride = size_t(w) * 3;
  if (raw.size() != (stride + 1) * h) return why = "size", false;
  rgb.clear();
  for (int y = 0; y < h; ++y) {
    if (raw[y * (stride + 1)] != 0) return why = "filter", false;
    rgb.insert(rgb.end(), raw.begin() + y * (stride + 1) + 1, raw.begin() + (y + 1) * (stride + 1));
  }
  return true;
}

}  // namespace somato::test
