// Rasterizer of a Figure: analytic coverage for lines and circles (distance to the shape, a
// one-pixel ramp), exact box coverage for rectangles, pixel-font text. A polyline is first
// rendered into a coverage mask (the max over its segments) and composited once, so that its
// joints are not painted twice.
#include "figure.hpp"

#include <algorithm>
#include <cmath>

namespace tether::figure {
namespace {

class Canvas {
 public:
  Canvas(int width, int height, const Color& background)
      : width_(width), height_(height), rgb_(static_cast<std::size_t>(width) * height * 3), mask_(static_cast<std::size_t>(width) * height, 0.0f) {
    for (std::size_t i = 0; i < rgb_.size(); i += 3) {
      rgb_[i] = static_cast<float>(background.r);
      rgb_[i + 1] = static_cast<float>(background.g);
      rgb_[i + 2] = static_cast<float>(background.b);
    }
  }

  void blend(int x, int y, const Color& c, double coverage) {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
    const float a = static_cast<float>(std::clamp(coverage * c.a, 0.0, 1.0));
    if (a <= 0.0f) return;
    float* p = &rgb_[(static_cast<std::size_t>(y) * width_ + x) * 3];
    p[0] += a * (static_cast<float>(c.r) - p[0]);
    p[1] += a * (static_cast<float>(c.g) - p[1]);
    p[2] += a * (static_cast<float>(c.b) - p[2]);
  }

  void draw(const Polyline& line) {
    if (line.points.size() < 2 || line.width <= 0.0) return;
    const double half = 0.5 * line.width;
    const double reach = half + 1.0;
    int x0 = width_, y0 = height_, x1 = -1, y1 = -1;
    double arc = 0.0;  // path length at the start of the current segment, for dashes
    const bool dashed = line.dash > 0.0 && line.gap > 0.0;
    const double period = line.dash + line.gap;
    for (std::size_t k = 1; k < line.points.size(); ++k) {
      const Eigen::Vector2d a = line.points[k - 1];
      const Eigen::Vector2d b = line.points[k];
      const Eigen::Vector2d ab = b - a;
      const double length = ab.norm();
      const int sx0 = std::max(0, static_cast<int>(std::floor(std::min(a.x(), b.x()) - reach)));
      const int sy0 = std::max(0, static_cast<int>(std::floor(std::min(a.y(), b.y()) - reach)));
      const int sx1 = std::min(width_ - 1, static_cast<int>(std::ceil(std::max(a.x(), b.x()) + reach)));
      const int sy1 = std::min(height_ - 1, static_cast<int>(std::ceil(std::max(a.y(), b.y()) + reach)));
      for (int y = sy0; y <= sy1; ++y) {
        for (int x = sx0; x <= sx1; ++x) {
          const Eigen::Vector2d p(x + 0.5, y + 0.5);
          double t = length > 0.0 ? (p - a).dot(ab) / (length * length) : 0.0;
          t = std::clamp(t, 0.0, 1.0);
          const double d = (p - (a + t * ab)).norm();
          double coverage = std::clamp(half + 0.5 - d, 0.0, 1.0);
          if (coverage <= 0.0) continue;
          if (dashed) {
            const double phase = std::fmod(arc + t * length, period);
            if (phase > line.dash) continue;
          }
          float& m = mask_[static_cast<std::size_t>(y) * width_ + x];
          m = std::max(m, static_cast<float>(coverage));
        }
      }
      if (sx0 <= sx1 && sy0 <= sy1) {
        x0 = std::min(x0, sx0);
        y0 = std::min(y0, sy0);
        x1 = std::max(x1, sx1);
        y1 = std::max(y1, sy1);
      }
      arc += length;
    }
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        float& m = mask_[static_cast<std::size_t>(y) * width_ + x];
        if (m > 0.0f) blend(x, y, line.color, m);
        m = 0.0f;
      }
    }
  }

  void fill_rect(double rx, double ry, double rw, double rh, const Color& c) {
    if (rw <= 0.0 || rh <= 0.0 || c.a <= 0.0) return;
    const int xa = std::max(0, static_cast<int>(std::floor(rx)));
    const int ya = std::max(0, static_cast<int>(std::floor(ry)));
    const int xb = std::min(width_ - 1, static_cast<int>(std::ceil(rx + rw)) - 1);
    const int yb = std::min(height_ - 1, static_cast<int>(std::ceil(ry + rh)) - 1);
    for (int y = ya; y <= yb; ++y) {
      const double cy = std::min(y + 1.0, ry + rh) - std::max(static_cast<double>(y), ry);
      for (int x = xa; x <= xb; ++x) {
        const double cx = std::min(x + 1.0, rx + rw) - std::max(static_cast<double>(x), rx);
        blend(x, y, c, std::clamp(cx, 0.0, 1.0) * std::clamp(cy, 0.0, 1.0));
      }
    }
  }

  void draw(const Rect& r) {
    fill_rect(r.x, r.y, r.w, r.h, r.fill);
    if (r.stroke_width > 0.0) {
      Polyline outline;
      outline.color = r.stroke;
      outline.width = r.stroke_width;
      outline.points = {{r.x, r.y}, {r.x + r.w, r.y}, {r.x + r.w, r.y + r.h}, {r.x, r.y + r.h}, {r.x, r.y}};
      draw(outline);
    }
  }

  void draw(const Circle& c) {
    const int xa = std::max(0, static_cast<int>(std::floor(c.x - c.r - 1.0)));
    const int ya = std::max(0, static_cast<int>(std::floor(c.y - c.r - 1.0)));
    const int xb = std::min(width_ - 1, static_cast<int>(std::ceil(c.x + c.r + 1.0)));
    const int yb = std::min(height_ - 1, static_cast<int>(std::ceil(c.y + c.r + 1.0)));
    for (int y = ya; y <= yb; ++y) {
      for (int x = xa; x <= xb; ++x) {
        const double d = std::hypot(x + 0.5 - c.x, y + 0.5 - c.y);
        blend(x, y, c.fill, std::clamp(c.r + 0.5 - d, 0.0, 1.0));
      }
    }
  }

  void draw(const Text& t) {
    const double w = text_width(t.text, t.scale);
    const double h = text_height(t.scale);
    double along = 0.0;  // offset of the first glyph from the anchor, along the reading direction
    if (t.anchor == Anchor::kMiddle) along = -0.5 * w;
    if (t.anchor == Anchor::kEnd) along = -w;
    const int s = t.scale;
    for (std::size_t i = 0; i < t.text.size(); ++i) {
      const std::uint8_t* rows = glyph_rows(t.text[i]);
      const double glyph_along = along + 6.0 * s * static_cast<double>(i);
      for (int r = 0; r < kGlyphRows; ++r) {
        for (int col = 0; col < 5; ++col) {
          if (!(rows[r] & (1u << (4 - col)))) continue;
          // Font pixel (col, r) from the glyph's top-left, then placed (and rotated) on the page.
          const double u = glyph_along + col * s;  // along the text
          const double v = -0.5 * h + r * s;       // across, down from the middle line
          double px, py;
          if (!t.vertical) {
            px = t.x + u;
            py = t.y + v;
          } else {
            px = t.x + v;
            py = t.y - u - s;
          }
          const int ix = static_cast<int>(std::lround(px));
          const int iy = static_cast<int>(std::lround(py));
          for (int dy = 0; dy < s; ++dy) {
            for (int dx = 0; dx < s; ++dx) blend(ix + dx, iy + dy, t.color, 1.0);
          }
        }
      }
    }
  }

  void draw(const Image& image) {
    if (image.width <= 0 || image.height <= 0 || image.w <= 0.0 || image.h <= 0.0) return;
    const int xa = std::max(0, static_cast<int>(std::floor(image.x)));
    const int ya = std::max(0, static_cast<int>(std::floor(image.y)));
    const int xb = std::min(width_ - 1, static_cast<int>(std::ceil(image.x + image.w)) - 1);
    const int yb = std::min(height_ - 1, static_cast<int>(std::ceil(image.y + image.h)) - 1);
    for (int y = ya; y <= yb; ++y) {
      const int sy = std::clamp(static_cast<int>((y + 0.5 - image.y) / image.h * image.height), 0, image.height - 1);
      for (int x = xa; x <= xb; ++x) {
        const int sx = std::clamp(static_cast<int>((x + 0.5 - image.x) / image.w * image.width), 0, image.width - 1);
        const std::uint8_t* p = &image.rgba[(static_cast<std::size_t>(sy) * image.width + sx) * 4];
        blend(x, y, Color{p[0] / 255.0, p[1] / 255.0, p[2] / 255.0, p[3] / 255.0}, 1.0);
      }
    }
  }

  std::vector<std::uint8_t> to_rgb8() const {
    std::vector<std::uint8_t> out(rgb_.size());
    for (std::size_t i = 0; i < rgb_.size(); ++i) {
      out[i] = static_cast<std::uint8_t>(std::lround(std::clamp(rgb_[i], 0.0f, 1.0f) * 255.0f));
    }
    return out;
  }

 private:
  int width_, height_;
  std::vector<float> rgb_;
  std::vector<float> mask_;
};

}  // namespace

std::vector<std::uint8_t> rasterize(const Figure& figure) {
  Canvas canvas(figure.width, figure.height, figure.background);
  for (const Item& item : figure.items) {
    std::visit([&canvas](const auto& primitive) { canvas.draw(primitive); }, item);
  }
  return canvas.to_rgb8();
}

}  // namespace tether::figure
