// A minimal vector figure (lines, rectangles, circles, text, images in pixel coordinates, y
// down) and its two outputs: SVG text, and a raster rendered by a small anti-aliasing
// rasterizer and written as PNG by our own encoder (deflate with fixed Huffman codes, so no
// image or compression library is needed). Internal to the evaluation's plots.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace tether::figure {

struct Color {
  double r = 0.0, g = 0.0, b = 0.0;  ///< [0, 1]
  double a = 1.0;                    ///< opacity [0, 1]
};

struct Polyline {
  std::vector<Eigen::Vector2d> points;  ///< [px]
  Color color;
  double width = 1.0;   ///< [px]
  double dash = 0.0;    ///< dash length [px]; 0 draws a solid line
  double gap = 0.0;     ///< gap between dashes [px]
};

struct Rect {
  double x = 0.0, y = 0.0, w = 0.0, h = 0.0;  ///< top-left corner and size [px]
  Color fill;                                 ///< a == 0: not filled
  Color stroke;                               ///< used when stroke_width > 0
  double stroke_width = 0.0;                  ///< [px]
};

struct Circle {
  double x = 0.0, y = 0.0, r = 1.0;  ///< centre and radius [px]
  Color fill;
};

enum class Anchor { kStart, kMiddle, kEnd };

/// Text in the built-in 5x7 pixel font; (x, y) is the anchor on the line's vertical middle.
struct Text {
  double x = 0.0, y = 0.0;
  std::string text;        ///< ASCII; other bytes show as '?'
  int scale = 2;           ///< font pixel size [px]; a glyph is 5 x 7 font pixels, the advance 6
  Color color;
  Anchor anchor = Anchor::kStart;
  bool vertical = false;   ///< rotated to read bottom to top
};

/// An RGBA image stretched over a rectangle (nearest neighbour).
struct Image {
  double x = 0.0, y = 0.0, w = 0.0, h = 0.0;  ///< [px]
  int width = 0, height = 0;                  ///< pixels of `rgba`
  std::vector<std::uint8_t> rgba;             ///< width * height * 4, row major, top row first
};

using Item = std::variant<Polyline, Rect, Circle, Text, Image>;

struct Figure {
  int width = 800, height = 600;  ///< [px]
  Color background{1.0, 1.0, 1.0, 1.0};
  std::vector<Item> items;        ///< painted in order
};

/// Width of a text line in the pixel font [px].
double text_width(const std::string& text, int scale);
/// Height of a glyph cell's body (cap height) in the pixel font [px].
inline double text_height(int scale) { return 7.0 * scale; }

/// The 5x7 glyph of c, rows top to bottom, bit 4 the leftmost column; 9 rows (two below the
/// baseline for descenders). Unknown characters give '?'.
const std::uint8_t* glyph_rows(char c);
constexpr int kGlyphRows = 9;

std::string to_svg(const Figure& figure);

/// Renders to 8-bit RGB, width * height * 3 bytes.
std::vector<std::uint8_t> rasterize(const Figure& figure);

/// PNG bytes of an 8-bit image with 3 (RGB) or 4 (RGBA) channels.
std::vector<std::uint8_t> encode_png(int width, int height, int channels, const std::vector<std::uint8_t>& pixels);

/// The zlib stream (RFC 1950/1951) of `data`, deflated with fixed Huffman codes.
std::vector<std::uint8_t> zlib_compress(const std::vector<std::uint8_t>& data);

std::string base64(const std::vector<std::uint8_t>& bytes);

}  // namespace tether::figure
