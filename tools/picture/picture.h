// tools/picture/picture.h -- a small raster canvas with PNG and SVG writers (for model pictures;
// part of the command-line program, not of the libraries).
//
// Coordinates are pixels: x to the right, y downwards, origin at the top-left corner of the
// image; a pixel (i, j) covers [i, i+1) x [j, j+1) and is painted when its centre
// (i + 0.5, j + 0.5) lies inside a shape (no anti-aliasing). Every drawing call paints the
// raster at once and also appends the same primitive to an SVG display list, so the PNG and
// the SVG of one Canvas show the same picture (the SVG with exact vector shapes and real text).
//
// The PNG writer is self-contained (no zlib): 8-bit RGB, filter type 0 on every row, the
// zlib stream made of stored (uncompressed) deflate blocks of at most 65535 bytes, chunk
// CRC-32 (ISO 3309 / PNG spec) and zlib Adler-32.
//
//   Canvas c(200, 100);
//   c.fillCircle(50, 50, 20, {255, 0, 0});
//   c.line(0, 0, 199, 99, {0, 0, 255}, 2);
//   c.text(4, 4, "Front", {0, 0, 0}, 2);
//   c.writePng("a.png");  c.writeSvg("a.svg");
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace somato {

/// An 8-bit RGB colour.
struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
  bool operator!=(const Rgb& o) const { return !(*this == o); }
};

/// A point in pixel coordinates (x right, y down).
struct Point2 {
  double x = 0, y = 0;
};

class Canvas {
 public:
  /// A width x height image (pixels, each >= 1 and <= 16384) filled with `background`.
  /// Throws std::invalid_argument on a bad size.
  Canvas(int width_px, int height_px, Rgb background = {255, 255, 255});

  int width() const { return width_; }
  int height() const { return height_; }
  /// The colour of pixel (x, y); throws std::out_of_range outside the image.
  Rgb pixel(int x, int y) const;
  /// The raster, row-major, 3 bytes (R, G, B) per pixel, width*height*3 bytes.
  const std::vector<std::uint8_t>& rgb() const { return rgb_; }

  /// A straight segment of the given width (px) with round ends.
  void line(double x0, double y0, double x1, double y1, Rgb color, double width_px = 1);
  /// An open polyline through `points` (segments of the given width, round joins).
  void polyline(const std::vector<Point2>& points, Rgb color, double width_px = 1);
  /// A filled disc of centre (cx, cy) and radius r (px).
  void fillCircle(double cx, double cy, double radius_px, Rgb color);
  /// A filled simple or self-intersecting polygon (even-odd rule); >= 3 vertices, else
  /// nothing is drawn. With outline_px > 0 the closed outline is drawn on top in `outline`.
  void fillPolygon(const std::vector<Point2>& points, Rgb color, double outline_px = 0,
                   Rgb outline = {0, 0, 0});
  /// A filled ellipse with centre (cx, cy), semi-axes a (along the direction at
  /// angle_rad from the +x axis, towards +y) and b (px); optional outline as fillPolygon.
  void fillEllipse(double cx, double cy, double a_px, double b_px, double angle_rad, Rgb color,
                   double outline_px = 0, Rgb outline = {0, 0, 0});
  /// Text with its top-left corner at (x, y), in a built-in 5x7 pixel font magnified by
  /// `scale` (glyph cell 6*scale x 8*scale px); lower case is drawn as upper case, characters
  /// without a glyph as '?'. The SVG gets a <text> element of the same height.
  void text(double x, double y, const std::string& s, Rgb color, int scale = 1);
  /// Width in pixels that text(s, scale) occupies.
  static int textWidth(const std::string& s, int scale = 1);

  /// The image as PNG file bytes.
  std::string png() const;
  /// The picture as a standalone SVG document (width x height px, same primitives).
  std::string svg() const;
  /// Write png() / svg() to a file; throw std::runtime_error naming the file on failure.
  void writePng(const std::string& path) const;
  void writeSvg(const std::string& path) const;

 private:
  void fillSpans(const std::vector<Point2>& points, Rgb color);  // raster only
  void fillDisc(double cx, double cy, double r, Rgb color);      // raster only
  void strokeSegment(double x0, double y0, double x1, double y1, double w, Rgb color);
  // Raster only: the closed outline through `points`, width w_px (nothing for w_px <= 0).
  void strokeOutline(const std::vector<Point2>& points, double w_px, Rgb color);
  void put(int x, int y, Rgb c) {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
    std::uint8_t* p = &rgb_[3 * (static_cast<std::size_t>(y) * width_ + x)];
    p[0] = c.r, p[1] = c.g, p[2] = c.b;
  }
  int width_, height_;
  std::vector<std::uint8_t> rgb_;
  std::string svg_body_;
  Rgb background_;
};

/// CRC-32 (polynomial 0xEDB88320, initial and final XOR 0xFFFFFFFF) of n bytes, as used by
/// PNG chunks and gzip. crc32("123456789") == 0xCBF43926.
std::uint32_t crc32(const std::uint8_t* data, std::size_t n);
/// Adler-32 of n bytes (zlib, RFC 1950). adler32("Wikipedia") == 0x11E60398.
std::uint32_t adler32(const std::uint8_t* data, std::size_t n);
/// A zlib stream (RFC 1950) holding `data` in stored deflate blocks (RFC 1951 BTYPE 00).
std::string zlibStored(const std::uint8_t* data, std::size_t n);
/// PNG file bytes of a width x height 8-bit RGB image (rgb: width*height*3 bytes, row-major).
/// Throws std::invalid_argument if the sizes do not match.
std::string encodePng(int width_px, int height_px, const std::vector<std::uint8_t>& rgb);

}  // namespace somato
