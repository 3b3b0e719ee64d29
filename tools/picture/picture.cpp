#include <somato/core/io/files.h>
#include "picture/picture.h"

#include <somato/core/io/text.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace somato {

namespace {

// The built-in 5x7 font: 7 rows of 5 columns per glyph, '1' = ink.
struct Glyph {
  char c;
  const char* rows[7];
};
const Glyph kFont[] = {
    {'A', {"01110", "10001", "10001", "11111", "10001", "10001", "10001"}},
    {'B', {"11110", "10001", "10001", "11110", "10001", "10001", "11110"}},
    {'C', {"01110", "10001", "10000", "10000", "10000", "10001", "01110"}},
    {'D', {"11110", "10001", "10001", "10001", "10001", "10001", "11110"}},
    {'E', {"11111", "10000", "10000", "11110", "10000", "10000", "11111"}},
    {'F', {"11111", "10000", "10000", "11110", "10000", "10000", "10000"}},
    {'G', {"01110", "10001", "10000", "10111", "10001", "10001", "01111"}},
    {'H', {"10001", "10001", "10001", "11111", "10001", "10001", "10001"}},
    {'I', {"01110", "00100", "00100", "00100", "00100", "00100", "01110"}},
    {'J', {"00111", "00010", "00010", "00010", "00010", "10010", "01100"}},
    {'K', {"10001", "10010", "10100", "11000", "10100", "10010", "10001"}},
    {'L', {"10000", "10000", "10000", "10000", "10000", "10000", "11111"}},
    {'M', {"10001", "11011", "10101", "10101", "10001", "10001", "10001"}},
    {'N', {"10001", "10001", "11001", "10101", "10011", "10001", "10001"}},
    {'O', {"01110", "10001", "10001", "10001", "10001", "10001", "01110"}},
    {'P', {"11110", "10001", "10001", "11110", "10000", "10000", "10000"}},
    {'Q', {"01110", "10001", "10001", "10001", "10101", "10010", "01101"}},
    {'R', {"11110", "10001", "10001", "11110", "10100", "10010", "10001"}},
    {'S', {"01111", "10000", "10000", "01110", "00001", "00001", "11110"}},
    {'T', {"11111", "00100", "00100", "00100", "00100", "00100", "00100"}},
    {'U', {"10001", "10001", "10001", "10001", "10001", "10001", "01110"}},
    {'V', {"10001", "10001", "10001", "10001", "10001", "01010", "00100"}},
    {'W', {"10001", "10001", "10001", "10101", "10101", "10101", "01010"}},
    {'X', {"10001", "10001", "01010", "00100", "01010", "10001", "10001"}},
    {'Y', {"10001", "10001", "01010", "00100", "00100", "00100", "00100"}},
    {'Z', {"11111", "00001", "00010", "00100", "01000", "10000", "11111"}},
    {'0', {"01110", "10001", "10011", "10101", "11001", "10001", "01110"}},
    {'1', {"00100", "01100", "00100", "00100", "00100", "00100", "01110"}},
    {'2', {"01110", "10001", "00001", "00010", "00100", "01000", "11111"}},
    {'3', {"11111", "00010", "00100", "00010", "00001", "10001", "01110"}},
    {'4', {"00010", "00110", "01010", "10010", "11111", "00010", "00010"}},
    {'5', {"11111", "10000", "11110", "00001", "00001", "10001", "01110"}},
    {'6', {"00110", "01000", "10000", "11110", "10001", "10001", "01110"}},
    {'7', {"11111", "00001", "00010", "00100", "01000", "01000", "01000"}},
    {'8', {"01110", "10001", "10001", "01110", "10001", "10001", "01110"}},
    {'9', {"01110", "10001", "10001", "01111", "00001", "00010", "01100"}},
    {' ', {"00000", "00000", "00000", "00000", "00000", "00000", "00000"}},
    {'-', {"00000", "00000", "00000", "11111", "00000", "00000", "00000"}},
    {'_', {"00000", "00000", "00000", "00000", "00000", "00000", "11111"}},
    {'.', {"00000", "00000", "00000", "00000", "00000", "01100", "01100"}},
    {',', {"00000", "00000", "00000", "00000", "01100", "00100", "01000"}},
    {'(', {"00010", "00100", "01000", "01000", "01000", "00100", "00010"}},
    {')', {"01000", "00100", "00010", "00010", "00010", "00100", "01000"}},
    {':', {"00000", "01100", "01100", "00000", "01100", "01100", "00000"}},
    {'/', {"00000", "00001", "00010", "00100", "01000", "10000", "00000"}},
    {'+', {"00000", "00100", "00100", "11111", "00100", "00100", "00000"}},
    {'=', {"00000", "00000", "11111", "00000", "11111", "00000", "00000"}},
    {'\'', {"01100", "00100", "01000", "00000", "00000", "00000", "00000"}},
    {';', {"00000", "01100", "01100", "00000", "01100", "00100", "01000"}},
    {'%', {"11000", "11001", "00010", "00100", "01000", "10011", "00011"}},
    {'<', {"00010", "00100", "01000", "10000", "01000", "00100", "00010"}},
    {'>', {"01000", "00100", "00010", "00001", "00010", "00100", "01000"}},
    {'[', {"01110", "01000", "01000", "01000", "01000", "01000", "01110"}},
    {']', {"01110", "00010", "00010", "00010", "00010", "00010", "01110"}},
    {'*', {"00000", "00100", "10101", "01110", "10101", "00100", "00000"}},
    {'#', {"01010", "01010", "11111", "01010", "11111", "01010", "01010"}},
    {'!', {"00100", "00100", "00100", "00100", "00100", "00000", "00100"}},
    {'"', {"01010", "01010", "01010", "00000", "00000", "00000", "00000"}},
    {'?', {"01110", "10001", "00001", "00010", "00100", "00000", "00100"}},
};

const Glyph& glyphOf(char c) {
  if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  for (const Glyph& g : kFont)
    if (g.c == c) return g;
  for (const Glyph& g : kFont)
    if (g.c == '?') return g;
  return kFont[0];
}

std::string hex(Rgb c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

std::string pointList(const std::vector<Point2>& pts) {
  std::string s;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (i) s += ' ';
    s += num(pts[i].x) + "," + num(pts[i].y);
  }
  return s;
}

std::vector<Point2> ellipsePoints(double cx, double cy, double a, double b, double angle, int n) {
  std::vector<Point2> pts(n);
  const double ca = std::cos(angle), sa = std::sin(angle);
  for (int k = 0; k < n; ++k) {
    const double t = 2 * M_PI * k / n;
    const double u = a * std::cos(t), v = b * std::sin(t);
    pts[k] = {cx + ca * u - sa * v, cy + sa * u + ca * v};
  }
  return pts;
}

void appendBigEndian32(std::string& s, std::uint32_t v) {
  s += static_cast<char>((v >> 24) & 0xFF);
  s += static_cast<char>((v >> 16) & 0xFF);
  s += static_cast<char>((v >> 8) & 0xFF);
  s += static_cast<char>(v & 0xFF);
}

void appendChunk(std::string& png, const char type[4], const std::string& data) {
  appendBigEndian32(png, static_cast<std::uint32_t>(data.size()));
  std::string body(type, 4);
  body += data;
  png += body;
  appendBigEndian32(png, crc32(reinterpret_cast<const std::uint8_t*>(body.data()), body.size()));
}

void writeFile(const std::string& path, const std::string& bytes) {
  writeFileAtomically(path, bytes);
}

}  // namespace

// ---- checksums and PNG ---------------------------------------------------------------------

std::uint32_t crc32(const std::uint8_t* data, std::size_t n) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::uint32_t adler32(const std::uint8_t* data, std::size_t n) {
  const std::uint32_t mod = 65521;
  std::uint32_t a = 1, b = 0;
  for (std::size_t i = 0; i < n; ++i) {
    a = (a + data[i]) % mod;
    b = (b + a) % mod;
  }
  return (b << 16) | a;
}

std::string zlibStored(const std::uint8_t* data, std::size_t n) {
  std::string z;
  z += static_cast<char>(0x78);  // CMF: deflate, 32 KiB window
  z += static_cast<char>(0x01);  // FLG: no dictionary, fastest; (0x78 0x01) % 31 == 0
  std::size_t pos = 0;
  do {
    const std::size_t len = std::min<std::size_t>(65535, n - pos);
    const bool final = pos + len == n;
    z += static_cast<char>(final ? 1 : 0);  // BFINAL, BTYPE = 00 (stored)
    z += static_cast<char>(len & 0xFF);
    z += static_cast<char>((len >> 8) & 0xFF);
    z += static_cast<char>(~len & 0xFF);
    z += static_cast<char>((~len >> 8) & 0xFF);
    z.append(reinterpret_cast<const char*>(data) + pos, len);
    pos += len;
  } while (pos < n);
  appendBigEndian32(z, adler32(data, n));
  return z;
}

std::string encodePng(int width_px, int height_px, const std::vector<std::uint8_t>& rgb) {
  if (width_px < 1 || height_px < 1 ||
      rgb.size() != static_cast<std::size_t>(width_px) * height_px * 3)
    throw std::invalid_argument("encodePng: " + std::to_string(rgb.size()) +
                                " bytes do not make a " + std::to_string(width_px) + "x" +
                                std::to_string(height_px) + " RGB image");
  std::string png("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  appendBigEndian32(ihdr, static_cast<std::uint32_t>(width_px));
  appendBigEndian32(ihdr, static_cast<std::uint32_t>(height_px));
  ihdr += static_cast<char>(8);  // bit depth
  ihdr += static_cast<char>(2);  // colour type: truecolour RGB
  ihdr += static_cast<char>(0);  // compression: deflate
  ihdr += static_cast<char>(0);  // filter method 0
  ihdr += static_cast<char>(0);  // no interlace
  appendChunk(png, "IHDR", ihdr);
  const std::size_t stride = static_cast<std::size_t>(width_px) * 3;
  std::vector<std::uint8_t> raw;
  raw.reserve((stride + 1) * height_px);
  for (int y = 0; y < height_px; ++y) {
    raw.push_back(0);  // filter type None
    raw.insert(raw.end(), rgb.begin() + y * stride, rgb.begin() + (y + 1) * stride);
  }
  appendChunk(png, "IDAT", zlibStored(raw.data(), raw.size()));
  appendChunk(png, "IEND", "");
  return png;
}

// ---- canvas ------------------------------------------------------------------------------

Canvas::Canvas(int width_px, int height_px, Rgb background)
    : width_(width_px), height_(height_px), background_(background) {
  if (width_px < 1 || height_px < 1 || width_px > 16384 || height_px > 16384)
    throw std::invalid_argument("Canvas: bad size " + std::to_string(width_px) + "x" +
                                std::to_string(height_px) + " px");
  rgb_.resize(static_cast<std::size_t>(width_) * height_ * 3);
  for (std::size_t i = 0; i < rgb_.size(); i += 3)
    rgb_[i] = background.r, rgb_[i + 1] = background.g, rgb_[i + 2] = background.b;
}

Rgb Canvas::pixel(int x, int y) const {
  if (x < 0 || y < 0 || x >= width_ || y >= height_)
    throw std::out_of_range("Canvas::pixel(" + std::to_string(x) + ", " + std::to_string(y) +
                            ") outside " + std::to_string(width_) + "x" + std::to_string(height_));
  const std::uint8_t* p = &rgb_[3 * (static_cast<std::size_t>(y) * width_ + x)];
  return {p[0], p[1], p[2]};
}

void Canvas::fillSpans(const std::vector<Point2>& pts, Rgb color) {
  if (pts.size() < 3) return;
  double ymin = pts[0].y, ymax = pts[0].y;
  for (const Point2& p : pts) ymin = std::min(ymin, p.y), ymax = std::max(ymax, p.y);
  const int j0 = std::max(0, static_cast<int>(std::floor(ymin - 0.5)));
  const int j1 = std::min(height_ - 1, static_cast<int>(std::ceil(ymax - 0.5)));
  std::vector<double> xs;
  for (int j = j0; j <= j1; ++j) {
    const double yc = j + 0.5;
    xs.clear();
    for (size_t k = 0; k < pts.size(); ++k) {
      const Point2& a = pts[k];
      const Point2& b = pts[(k + 1) % pts.size()];
      if ((a.y <= yc) == (b.y <= yc)) continue;  // edge does not cross this scanline
      xs.push_back(a.x + (yc - a.y) / (b.y - a.y) * (b.x - a.x));
    }
    std::sort(xs.begin(), xs.end());
    for (size_t k = 0; k + 1 < xs.size(); k += 2) {
      const int i0 = std::max(0, static_cast<int>(std::ceil(xs[k] - 0.5)));
      const int i1 = std::min(width_ - 1, static_cast<int>(std::ceil(xs[k + 1] - 0.5)) - 1);
      for (int i = i0; i <= i1; ++i) put(i, j, color);
    }
  }
}

void Canvas::fillDisc(double cx, double cy, double r, Rgb color) {
  if (r <= 0) return;
  if (r < 0.75) {  // too small to cover a pixel centre reliably: paint the pixel it is in
    put(static_cast<int>(std::floor(cx)), static_cast<int>(std::floor(cy)), color);
    return;
  }
  const int j0 = std::max(0, static_cast<int>(std::floor(cy - r)));
  const int j1 = std::min(height_ - 1, static_cast<int>(std::ceil(cy + r)));
  const int i0 = std::max(0, static_cast<int>(std::floor(cx - r)));
  const int i1 = std::min(width_ - 1, static_cast<int>(std::ceil(cx + r)));
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const double dx = i + 0.5 - cx, dy = j + 0.5 - cy;
      if (dx * dx + dy * dy <= r * r) put(i, j, color);
    }
}

void Canvas::strokeSegment(double x0, double y0, double x1, double y1, double w, Rgb color) {
  const double dx = x1 - x0, dy = y1 - y0, len = std::hypot(dx, dy);
  if (w <= 1.5) {  // thin: one pixel per half-pixel step along the segment
    const int n = std::max(1, static_cast<int>(std::ceil(2 * len)));
    for (int k = 0; k <= n; ++k) {
      const double t = static_cast<double>(k) / n;
      put(static_cast<int>(std::floor(x0 + t * dx)), static_cast<int>(std::floor(y0 + t * dy)),
          color);
    }
    return;
  }
  const double h = w / 2;
  fillDisc(x0, y0, h, color);
  fillDisc(x1, y1, h, color);
  if (len <= 0) return;
  const double nx = -dy / len * h, ny = dx / len * h;
  fillSpans({{x0 + nx, y0 + ny}, {x1 + nx, y1 + ny}, {x1 - nx, y1 - ny}, {x0 - nx, y0 - ny}},
            color);
}

void Canvas::line(double x0, double y0, double x1, double y1, Rgb color, double width_px) {
  strokeSegment(x0, y0, x1, y1, width_px, color);
  svg_body_ += "<line x1=\"" + num(x0) + "\" y1=\"" + num(y0) + "\" x2=\"" + num(x1) + "\" y2=\"" +
               num(y1) + "\" stroke=\"" + hex(color) + "\" stroke-width=\"" + num(width_px) +
               "\" stroke-linecap=\"round\"/>\n";
}

void Canvas::polyline(const std::vector<Point2>& pts, Rgb color, double width_px) {
  if (pts.empty()) return;
  if (pts.size() == 1) strokeSegment(pts[0].x, pts[0].y, pts[0].x, pts[0].y, width_px, color);
  for (size_t k = 0; k + 1 < pts.size(); ++k)
    strokeSegment(pts[k].x, pts[k].y, pts[k + 1].x, pts[k + 1].y, width_px, color);
  svg_body_ += "<polyline points=\"" + pointList(pts) + "\" fill=\"none\" stroke=\"" + hex(color) +
               "\" stroke-width=\"" + num(width_px) +
               "\" stroke-linecap=\"round\" stroke-linejoin=\"round\"/>\n";
}

void Canvas::fillCircle(double cx, double cy, double radius_px, Rgb color) {
  fillDisc(cx, cy, radius_px, color);
  svg_body_ += "<circle cx=\"" + num(cx) + "\" cy=\"" + num(cy) + "\" r=\"" + num(radius_px) +
               "\" fill=\"" + hex(color) + "\"/>\n";
}

void Canvas::strokeOutline(const std::vector<Point2>& pts, double w_px, Rgb color) {
  if (w_px <= 0) return;
  for (size_t k = 0; k < pts.size(); ++k) {
    const Point2& a = pts[k];
    const Point2& b = pts[(k + 1) % pts.size()];
    strokeSegment(a.x, a.y, b.x, b.y, w_px, color);
  }
}

void Canvas::fillPolygon(const std::vector<Point2>& pts, Rgb color, double outline_px,
                         Rgb outline) {
  if (pts.size() < 3) return;
  fillSpans(pts, color);
  strokeOutline(pts, outline_px, outline);
  svg_body_ +=
      "<polygon points=\"" + pointList(pts) + "\" fill=\"" + hex(color) +
      "\" fill-rule=\"evenodd\"" +
      (outline_px > 0 ? " stroke=\"" + hex(outline) + "\" stroke-width=\"" + num(outline_px) + "\""
                      : std::string()) +
      "/>\n";
}

void Canvas::fillEllipse(double cx, double cy, double a_px, double b_px, double angle_rad,
                         Rgb color, double outline_px, Rgb outline) {
  const int n = std::clamp(static_cast<int>(std::max(a_px, b_px) * 2), 16, 256);
  const std::vector<Point2> pts = ellipsePoints(cx, cy, a_px, b_px, angle_rad, n);
  fillSpans(pts, color);
  strokeOutline(pts, outline_px, outline);
  svg_body_ +=
      "<ellipse cx=\"" + num(cx) + "\" cy=\"" + num(cy) + "\" rx=\"" + num(a_px) + "\" ry=\"" +
      num(b_px) + "\" transform=\"rotate(" + num(angle_rad * 180 / M_PI) + " " + num(cx) + " " +
      num(cy) + ")\" fill=\"" + hex(color) + "\"" +
      (outline_px > 0 ? " stroke=\"" + hex(outline) + "\" stroke-width=\"" + num(outline_px) + "\""
                      : std::string()) +
      "/>\n";
}

int Canvas::textWidth(const std::string& s, int scale) {
  return static_cast<int>(s.size()) * 6 * std::max(1, scale);
}

void Canvas::text(double x, double y, const std::string& s, Rgb color, int scale) {
  scale = std::max(1, scale);
  const int x0 = static_cast<int>(std::lround(x)), y0 = static_cast<int>(std::lround(y));
  for (size_t k = 0; k < s.size(); ++k) {
    const Glyph& g = glyphOf(s[k]);
    const int gx = x0 + static_cast<int>(k) * 6 * scale;
    for (int row = 0; row < 7; ++row)
      for (int col = 0; col < 5; ++col)
        if (g.rows[row][col] == '1')
          for (int dy = 0; dy < scale; ++dy)
            for (int dx = 0; dx < scale; ++dx)
              put(gx + col * scale + dx, y0 + row * scale + dy, color);
  }
  svg_body_ += "<text x=\"" + num(x) + "\" y=\"" + num(y + 7 * scale) +
               "\" font-family=\"monospace\" font-size=\"" + num(9.5 * scale) + "\" fill=\"" +
               hex(color) + "\">" + text::xmlEscape(s) + "</text>\n";
}

std::string Canvas::png() const { return encodePng(width_, height_, rgb_); }

std::string Canvas::svg() const {
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
         std::to_string(width_) + "\" height=\"" + std::to_string(height_) + "\" viewBox=\"0 0 " +
         std::to_string(width_) + " " + std::to_string(height_) +
         "\">\n<rect x=\"0\" y=\"0\" width=\"" + std::to_string(width_) + "\" height=\"" +
         std::to_string(height_) + "\" fill=\"" + hex(background_) + "\"/>\n" + svg_body_ +
         "</svg>\n";
}

void Canvas::writePng(const std::string& path) const { writeFile(path, png()); }
void Canvas::writeSvg(const std::string& path) const { writeFile(path, svg()); }

}  // namespace somato
