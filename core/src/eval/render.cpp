// A Figure drawn by Cairo: one painter for the three surfaces (an RGB image written as PNG, SVG,
// PDF), so that the three files show the same picture.
#include "figure.hpp"

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>

#include <cctype>
#include <cmath>
#include <memory>

namespace tether::figure {
namespace {

// fontconfig resolves the generic family to what the machine has (DejaVu Sans on Debian).
constexpr const char* kFontFamily = "sans-serif";

using SurfacePtr = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;
using ContextPtr = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;

void set_color(cairo_t* cr, const Color& c) { cairo_set_source_rgba(cr, c.r, c.g, c.b, c.a); }

void select_font(cairo_t* cr, double size, bool bold) {
  cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL, bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
}

// Cairo refuses a string that is not UTF-8 (and then draws nothing more): a stray byte of a
// label becomes '?'.
std::string valid_utf8(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    const std::size_t length = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
    bool ok = length > 0 && i + length <= text.size() && (length > 1 || c >= 0x20);
    for (std::size_t k = 1; ok && k < length; ++k) ok = (static_cast<unsigned char>(text[i + k]) >> 6) == 0x2;
    if (ok) {
      out.append(text, i, length);
      i += length;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

struct Painter {
  cairo_t* cr;

  void operator()(const Polyline& line) const {
    if (line.points.size() < 2 || line.width <= 0.0) return;
    cairo_save(cr);
    cairo_new_path(cr);
    cairo_move_to(cr, line.points.front().x(), line.points.front().y());
    for (std::size_t i = 1; i < line.points.size(); ++i) cairo_line_to(cr, line.points[i].x(), line.points[i].y());
    cairo_set_line_width(cr, line.width);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    if (line.dash > 0.0 && line.gap > 0.0) {
      const double pattern[2] = {line.dash, line.gap};
      cairo_set_dash(cr, pattern, 2, 0.0);
      cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    } else {
      cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    }
    set_color(cr, line.color);
    cairo_stroke(cr);
    cairo_restore(cr);
  }

  void operator()(const Rect& rect) const {
    cairo_new_path(cr);
    cairo_rectangle(cr, rect.x, rect.y, rect.w, rect.h);
    if (rect.fill.a > 0.0) {
      set_color(cr, rect.fill);
      cairo_fill_preserve(cr);
    }
    if (rect.stroke_width > 0.0) {
      set_color(cr, rect.stroke);
      cairo_set_line_width(cr, rect.stroke_width);
      cairo_stroke_preserve(cr);
    }
    cairo_new_path(cr);
  }

  void operator()(const Circle& circle) const {
    cairo_new_path(cr);
    cairo_arc(cr, circle.x, circle.y, circle.r, 0.0, 2.0 * M_PI);
    set_color(cr, circle.fill);
    cairo_fill(cr);
  }

  void operator()(const Text& text) const {
    if (text.text.empty()) return;
    const std::string utf8 = valid_utf8(text.text);
    cairo_save(cr);
    select_font(cr, text.size, text.bold);
    cairo_text_extents_t extents, capital;
    cairo_text_extents(cr, utf8.c_str(), &extents);
    cairo_text_extents(cr, "H", &capital);
    const double dx = text.anchor == Anchor::kStart    ? 0.0
                      : text.anchor == Anchor::kMiddle ? -0.5 * extents.x_advance
                                                       : -extents.x_advance;
    cairo_translate(cr, text.x, text.y);
    if (text.vertical) cairo_rotate(cr, -0.5 * M_PI);
    cairo_move_to(cr, dx, -0.5 * capital.y_bearing);  // y_bearing is minus the capital's height
    set_color(cr, text.color);
    cairo_show_text(cr, utf8.c_str());
    cairo_restore(cr);
  }

  void operator()(const Image& image) const {
    if (image.width <= 0 || image.height <= 0 ||
        image.rgba.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 4) {
      return;
    }
    SurfacePtr pixels(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, image.width, image.height), cairo_surface_destroy);
    cairo_surface_flush(pixels.get());
    unsigned char* data = cairo_image_surface_get_data(pixels.get());
    const int stride = cairo_image_surface_get_stride(pixels.get());
    for (int y = 0; y < image.height; ++y) {
      auto* row = reinterpret_cast<std::uint32_t*>(data + static_cast<std::ptrdiff_t>(y) * stride);
      for (int x = 0; x < image.width; ++x) {
        const std::uint8_t* p = &image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4];
        const std::uint32_t a = p[3];
        auto premultiplied = [a](std::uint32_t v) { return (v * a + 127) / 255; };
        row[x] = (a << 24) | (premultiplied(p[0]) << 16) | (premultiplied(p[1]) << 8) | premultiplied(p[2]);
      }
    }
    cairo_surface_mark_dirty(pixels.get());
    cairo_save(cr);
    cairo_new_path(cr);
    cairo_rectangle(cr, image.x, image.y, image.w, image.h);
    cairo_clip(cr);
    cairo_translate(cr, image.x, image.y);
    cairo_scale(cr, image.w / image.width, image.h / image.height);
    cairo_set_source_surface(cr, pixels.get(), 0.0, 0.0);
    cairo_pattern_set_filter(cairo_get_source(cr), CAIRO_FILTER_NEAREST);
    cairo_paint(cr);
    cairo_restore(cr);
  }
};

Status check(cairo_status_t status, const std::string& path) {
  if (status == CAIRO_STATUS_SUCCESS) return Status::ok();
  const Status::Code code = status == CAIRO_STATUS_WRITE_ERROR || status == CAIRO_STATUS_FILE_NOT_FOUND ? Status::Code::kIoError
                                                                                                        : Status::Code::kInternal;
  return Status::error(code,
                       path + ": " + (code == Status::Code::kIoError ? "cannot write: " : "") + cairo_status_to_string(status));
}

// Paints into `surface`; the status of the first drawing error, if any.
cairo_status_t paint(cairo_surface_t* surface, const Figure& figure) {
  ContextPtr cr(cairo_create(surface), cairo_destroy);
  set_color(cr.get(), figure.background);
  cairo_paint(cr.get());
  const Painter painter{cr.get()};
  for (const Item& item : figure.items) std::visit(painter, item);
  return cairo_status(cr.get());
}

}  // namespace

double text_width(const std::string& text, double size, bool bold) {
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_A8, 1, 1), cairo_surface_destroy);
  ContextPtr cr(cairo_create(surface.get()), cairo_destroy);
  select_font(cr.get(), size, bold);
  cairo_text_extents_t extents;
  cairo_text_extents(cr.get(), valid_utf8(text).c_str(), &extents);
  return extents.x_advance;
}

Status write_figure(const Figure& figure, const std::string& path) {
  std::string extension;
  if (const std::size_t dot = path.rfind('.'); dot != std::string::npos) extension = path.substr(dot + 1);
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const double width = figure.width, height = figure.height;
  if (extension == "png") {
    SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, figure.width, figure.height), cairo_surface_destroy);
    if (Status s = check(paint(surface.get(), figure), path); !s) return s;
    return check(cairo_surface_write_to_png(surface.get(), path.c_str()), path);
  }
  // Vector surfaces write as they go and report an unwritable file by their own status.
  SurfacePtr surface(nullptr, cairo_surface_destroy);
  if (extension == "svg") {
    surface.reset(cairo_svg_surface_create(path.c_str(), width, height));
  } else if (extension == "pdf") {
    surface.reset(cairo_pdf_surface_create(path.c_str(), width, height));  // 1 px = 1 pt
  } else {
    return Status::error(Status::Code::kInvalidArgument, path + ": a figure is written as .png, .svg or .pdf");
  }
  if (Status s = check(cairo_surface_status(surface.get()), path); !s) return s;
  const cairo_status_t painted = paint(surface.get(), figure);
  cairo_surface_finish(surface.get());
  if (Status s = check(painted, path); !s) return s;
  return check(cairo_surface_status(surface.get()), path);
}

}  // namespace tether::figure
