// A minimal vector figure (lines, rectangles, circles, text, images in pixel coordinates, y
// down), drawn by Cairo to PNG, SVG or PDF: anti-aliased, with a real sans-serif font found by
// fontconfig. Internal to the evaluation's plots.
#pragma once

#include <tether/status.hpp>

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
  double width = 1.0;  ///< [px]
  double dash = 0.0;   ///< dash length [px]; 0 draws a solid line
  double gap = 0.0;    ///< gap between dashes [px]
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

/// One line of sans-serif text; (x, y) is the anchor on the line's vertical middle (half the
/// capital height above the baseline).
struct Text {
  double x = 0.0, y = 0.0;
  std::string text;    ///< UTF-8
  double size = 15.0;  ///< font size (em) [px]
  bool bold = false;
  Color color;
  Anchor anchor = Anchor::kStart;
  bool vertical = false;  ///< rotated to read bottom to top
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
  std::vector<Item> items;  ///< painted in order
};

/// Width of a line of text as write_figure draws it [px].
double text_width(const std::string& text, double size, bool bold = false);

/// Draws `figure` to `path`: PNG, SVG or PDF by the path's extension (any case). Errors name the
/// file: another extension, a file that cannot be written.
Status write_figure(const Figure& figure, const std::string& path);

}  // namespace tether::figure
