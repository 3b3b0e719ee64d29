// Tests of core/picture.cpp: the raster canvas, the PNG encoder (decoded here by an independent
// minimal decoder for stored deflate blocks, with bitwise CRC-32 and plain Adler-32) and SVG.
#include "picture/picture.h"

#include "test_support.h"

#include <tinyxml2.h>

#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>

namespace somato {
namespace picture_test {

// ---- an independent decoder --------------------------------------------------------------

std::uint32_t be32(const std::string& s, size_t at) {
  return (std::uint32_t(std::uint8_t(s[at])) << 24) |
         (std::uint32_t(std::uint8_t(s[at + 1])) << 16) |
         (std::uint32_t(std::uint8_t(s[at + 2])) << 8) | std::uint32_t(std::uint8_t(s[at + 3]));
}

// Bit-at-a-time CRC-32 (no table): the definition, not the implementation under test.
std::uint32_t crcBitwise(const std::string& s) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (char ch : s) {
    c ^= std::uint8_t(ch);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

std::uint32_t adlerPlain(const std::string& s) {
  std::uint64_t a = 1, b = 0;
  for (char ch : s) {
    a = (a + std::uint8_t(ch)) % 65521;
    b = (b + a) % 65521;
  }
  return std::uint32_t((b << 16) | a);
}

struct Decoded {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  int stored_blocks = 0;
  std::vector<std::string> chunk_types;
};

// Decodes a PNG that uses only stored deflate blocks and filter type 0; throws on anything
// else or on a bad checksum.
Decoded decodePng(const std::string& png) {
  if (png.compare(0, 8, std::string("\x89PNG\r\n\x1a\n", 8)) != 0)
    throw std::runtime_error("bad signature");
  Decoded d;
  std::string idat;
  size_t at = 8;
  while (at < png.size()) {
    if (at + 12 > png.size()) throw std::runtime_error("truncated chunk");
    const std::uint32_t len = be32(png, at);
    const std::string type = png.substr(at + 4, 4);
    const std::string body = png.substr(at + 4, 4 + len);
    if (crcBitwise(body) != be32(png, at + 8 + len)) throw std::runtime_error("bad CRC in " + type);
    const std::string data = png.substr(at + 8, len);
    d.chunk_types.push_back(type);
    if (type == "IHDR") {
      d.width = int(be32(data, 0));
      d.height = int(be32(data, 4));
      if (data[8] != 8 || data[9] != 2 || data[10] || data[11] || data[12])
        throw std::runtime_error("unexpected IHDR");
    } else if (type == "IDAT") {
      idat += data;
    }
    at += 12 + len;
  }
  if (d.chunk_types.front() != "IHDR" || d.chunk_types.back() != "IEND")
    throw std::runtime_error("chunk order");
  // zlib: CMF/FLG, stored blocks, Adler-32.
  if (((std::uint8_t(idat[0]) << 8) | std::uint8_t(idat[1])) % 31 != 0 || (idat[0] & 0x0F) != 8)
    throw std::runtime_error("bad zlib header");
  std::string raw;
  size_t p = 2;
  for (bool final = false; !final;) {
    const std::uint8_t hdr = std::uint8_t(idat[p]);
    final = hdr & 1;
    if ((hdr >> 1) != 0) throw std::runtime_error("not a stored block");
    const unsigned len = std::uint8_t(idat[p + 1]) | (std::uint8_t(idat[p + 2]) << 8);
    const unsigned nlen = std::uint8_t(idat[p + 3]) | (std::uint8_t(idat[p + 4]) << 8);
    if ((len ^ 0xFFFFu) != nlen) throw std::runtime_error("LEN/NLEN mismatch");
    raw += idat.substr(p + 5, len);
    p += 5 + len;
    ++d.stored_blocks;
  }
  if (adlerPlain(raw) != be32(idat, p)) throw std::runtime_error("bad Adler-32");
  if (p + 4 != idat.size()) throw std::runtime_error("trailing bytes in IDAT");
  const size_t stride = size_t(d.width) * 3;
  if (raw.size() != (stride + 1) * d.height) throw std::runtime_error("bad raw size");
  for (int y = 0; y < d.height; ++y) {
    if (raw[y * (stride + 1)] != 0) throw std::runtime_error("filter type not 0");
    const auto* row = reinterpret_cast<const std::uint8_t*>(raw.data()) + y * (stride + 1) + 1;
    d.rgb.insert(d.rgb.end(), row, row + stride);
  }
  return d;
}

int countColour(const Canvas& c, Rgb colour) {
  int n = 0;
  for (int y = 0; y < c.height(); ++y)
    for (int x = 0; x < c.width(); ++x) n += c.pixel(x, y) == colour;
  return n;
}

const Rgb kWhite{255, 255, 255}, kRed{255, 0, 0}, kBlue{0, 0, 255}, kGreen{0, 160, 0};

// ---- checksums ---------------------------------------------------------------------------

TEST(Picture, ChecksumsMatchKnownValues) {
  const std::string check = "123456789";
  const auto* p = reinterpret_cast<const std::uint8_t*>(check.data());
  EXPECT_EQ(crc32(p, check.size()), 0xCBF43926u);  // the standard CRC-32 check value
  const std::string wiki = "Wikipedia";
  EXPECT_EQ(adler32(reinterpret_cast<const std::uint8_t*>(wiki.data()), wiki.size()), 0x11E60398u);
  EXPECT_EQ(adler32(nullptr, 0), 1u);
  EXPECT_EQ(crc32(nullptr, 0), 0u);
  const std::string iend = "IEND";
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(iend.data()), 4), 0xAE426082u);
  // Table-driven CRC equals the bitwise definition on arbitrary bytes; Adler's modulus wraps.
  std::string bytes;
  for (int i = 0; i < 70000; ++i) bytes += char((i * 131 + 7) & 0xFF);
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()),
            crcBitwise(bytes));
  EXPECT_EQ(adler32(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()),
            adlerPlain(bytes));
}

TEST(Picture, ZlibStoredSplitsIntoBlocksOf65535) {
  std::vector<std::uint8_t> data(65535 * 2 + 10, 0xAB);
  const std::string z = zlibStored(data.data(), data.size());
  EXPECT_EQ(z.size(), 2 + 3 * 5 + data.size() + 4);
  EXPECT_EQ(std::uint8_t(z[2]), 0);  // first block not final
  EXPECT_EQ(std::uint8_t(z[2 + 5 + 65535]), 0);
  EXPECT_EQ(std::uint8_t(z[2 + 2 * (5 + 65535)]), 1);  // last block final
  const std::string empty = zlibStored(nullptr, 0);
  EXPECT_EQ(empty.size(), 2u + 5 + 4);  // one empty final block
}

// ---- PNG round trip ------------------------------------------------------------------------

TEST(Picture, PngDecodesToTheCanvasPixels) {
  Canvas c(200, 150);  // 90 000 raw bytes: two stored blocks
  c.fillCircle(50, 50, 20, kRed);
  c.fillPolygon({{120, 20}, {180, 20}, {150, 80}}, kBlue);
  c.line(10, 140, 190, 140, kGreen, 3);
  const std::string png = c.png();
  const Decoded d = decodePng(png);
  EXPECT_EQ(d.width, 200);
  EXPECT_EQ(d.height, 150);
  EXPECT_EQ(d.stored_blocks, 2);
  EXPECT_EQ(d.rgb, c.rgb());
  auto at = [&](int x, int y) {
    const std::uint8_t* q = &d.rgb[3 * (y * 200 + x)];
    return Rgb{q[0], q[1], q[2]};
  };
  EXPECT_EQ(at(50, 50), kRed);
  EXPECT_EQ(at(150, 30), kBlue);
  EXPECT_EQ(at(100, 140), kGreen);
  EXPECT_EQ(at(5, 5), kWhite);
  EXPECT_EQ(at(150, 100), kWhite);
  // The file ends with the IEND chunk: length 0, "IEND", CRC AE 42 60 82.
  EXPECT_EQ(png.substr(png.size() - 12), std::string("\0\0\0\0IEND\xAE\x42\x60\x82", 12));
  EXPECT_THROW(encodePng(2, 2, std::vector<std::uint8_t>(11)), std::invalid_argument);
}

TEST(Picture, WrittenFileIsTheSameBytes) {
  Canvas c(3, 2, {10, 20, 30});
  const std::string dir = test::tempDir("picture_write");
  c.writePng(dir + "/a.png");
  EXPECT_EQ(test::readFile(dir + "/a.png"), c.png());
  const Decoded d = decodePng(test::readFile(dir + "/a.png"));
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(d.rgb[3 * i], 10);
    EXPECT_EQ(d.rgb[3 * i + 1], 20);
    EXPECT_EQ(d.rgb[3 * i + 2], 30);
  }
  EXPECT_THROW(c.writePng(dir + "/no/such/dir/a.png"), std::runtime_error);
}

// ---- raster geometry ---------------------------------------------------------------------

TEST(Picture, ShapesCoverTheRightPixels) {
  {
    Canvas c(30, 30);
    c.fillPolygon({{2, 2}, {12, 2}, {12, 12}, {2, 12}}, kBlue);  // exactly 10 x 10 pixels
    EXPECT_EQ(countColour(c, kBlue), 100);
    EXPECT_EQ(c.pixel(2, 2), kBlue);
    EXPECT_EQ(c.pixel(11, 11), kBlue);
    EXPECT_EQ(c.pixel(12, 12), kWhite);
    EXPECT_EQ(c.pixel(1, 5), kWhite);
  }
  {
    Canvas c(100, 100);
    c.fillCircle(50, 50, 20, kRed);
    EXPECT_NEAR(countColour(c, kRed), M_PI * 400, 0.02 * M_PI * 400);
    EXPECT_EQ(c.pixel(50, 69), kRed);
    EXPECT_EQ(c.pixel(50, 71), kWhite);
  }
  {
    // Ellipse with semi-axes 30 and 10, major axis at 45 degrees.
    Canvas c(100, 100);
    c.fillEllipse(50, 50, 30, 10, M_PI / 4, kGreen);
    EXPECT_NEAR(countColour(c, kGreen), M_PI * 300, 0.04 * M_PI * 300);
    const double d = 25 / std::sqrt(2.0);
    EXPECT_EQ(c.pixel(int(50 + d), int(50 + d)), kGreen);  // along the major axis
    EXPECT_EQ(c.pixel(int(50 + d), int(50 - d)), kWhite);  // along the minor axis, beyond b
    EXPECT_EQ(c.pixel(int(50 + 5), int(50 - 5)), kGreen);  // along the minor axis, within b
  }
  {
    // A thick line is a rectangle with round ends: width 5 over 60 px.
    Canvas c(100, 40);
    c.line(20, 20, 80, 20, kRed, 5);
    EXPECT_NEAR(countColour(c, kRed), 60 * 5 + M_PI * 6.25, 20);
    EXPECT_EQ(c.pixel(50, 18), kRed);
    EXPECT_EQ(c.pixel(50, 23), kWhite);
    // Thin diagonal line: every column between the ends has a pixel of it.
    Canvas t(50, 50);
    t.line(0.5, 0.5, 49.5, 30.5, kBlue, 1);
    for (int x = 0; x < 50; ++x) {
      int n = 0;
      for (int y = 0; y < 50; ++y) n += t.pixel(x, y) == kBlue;
      EXPECT_GE(n, 1) << "column " << x;
    }
  }
  {
    // Text: the stem of an 'I' (column 2 of the 5x7 cell) is inked, the cell corner is not.
    Canvas c(40, 20);
    c.text(1, 1, "I", {0, 0, 0}, 2);
    EXPECT_EQ(c.pixel(1 + 2 * 2, 1 + 2 * 3), (Rgb{0, 0, 0}));
    EXPECT_EQ(c.pixel(1, 1 + 2 * 3), kWhite);
    EXPECT_EQ(Canvas::textWidth("abc", 2), 36);
  }
  // Drawing off the image is clipped, not a crash.
  Canvas c(10, 10);
  c.fillCircle(-100, -100, 50, kRed);
  c.fillPolygon({{-5, -5}, {50, 0}, {0, 50}}, kRed);
  c.line(-20, 5, 30, 5, kBlue, 4);
  EXPECT_EQ(c.pixel(9, 5), kBlue);
  EXPECT_THROW(c.pixel(10, 0), std::out_of_range);
  EXPECT_THROW(Canvas(0, 5), std::invalid_argument);
}

// ---- SVG ---------------------------------------------------------------------------------

TEST(Picture, SvgIsWellFormedAndHoldsEveryPrimitive) {
  Canvas c(120, 80);
  c.fillCircle(10, 10, 5, kRed);
  c.fillPolygon({{20, 20}, {40, 20}, {30, 40}}, kBlue, 1, {0, 0, 0});
  c.fillEllipse(60, 40, 20, 8, 0.3, kGreen, 1);
  c.line(0, 0, 100, 70, kRed, 2);
  c.polyline({{1, 1}, {5, 9}, {20, 3}}, kBlue, 1.5);
  c.text(2, 60, "m_x <&> \"t\"", {0, 0, 0}, 1);
  const std::string svg = c.svg();
  tinyxml2::XMLDocument doc;
  ASSERT_EQ(doc.Parse(svg.c_str()), tinyxml2::XML_SUCCESS) << doc.ErrorStr() << "\n" << svg;
  const tinyxml2::XMLElement* root = doc.RootElement();
  ASSERT_NE(root, nullptr);
  EXPECT_STREQ(root->Name(), "svg");
  EXPECT_STREQ(root->Attribute("xmlns"), "http://www.w3.org/2000/svg");
  EXPECT_EQ(root->IntAttribute("width"), 120);
  EXPECT_EQ(root->IntAttribute("height"), 80);
  std::map<std::string, int> counts;
  for (const auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement())
    counts[e->Name()]++;
  EXPECT_EQ(counts["rect"], 1);  // background
  EXPECT_EQ(counts["circle"], 1);
  EXPECT_EQ(counts["polygon"], 1);
  EXPECT_EQ(counts["ellipse"], 1);
  EXPECT_EQ(counts["line"], 1);
  EXPECT_EQ(counts["polyline"], 1);
  ASSERT_EQ(counts["text"], 1);
  EXPECT_STREQ(root->FirstChildElement("text")->GetText(), "m_x <&> \"t\"");
  EXPECT_STREQ(root->FirstChildElement("circle")->Attribute("fill"), "#ff0000");
  EXPECT_DOUBLE_EQ(root->FirstChildElement("ellipse")->DoubleAttribute("rx"), 20);
}

}  // namespace picture_test
}  // namespace somato
