// SVG output of a Figure. Text uses a monospace font sized to the pixel font's metrics, so the
// layout computed for the raster holds in the SVG too.
#include "figure.hpp"

#include <cstdio>

namespace tether::figure {
namespace {

std::string num(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.2f", v);
  std::string s = buffer;
  // "12.50" -> "12.5", "3.00" -> "3": shorter files, same picture.
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s == "-0") s = "0";
  return s;
}

std::string rgb(const Color& c) {
  char buffer[32];
  auto channel = [](double v) { return static_cast<int>(v <= 0.0 ? 0 : v >= 1.0 ? 255 : v * 255.0 + 0.5); };
  std::snprintf(buffer, sizeof(buffer), "#%02x%02x%02x", channel(c.r), channel(c.g), channel(c.b));
  return buffer;
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default:
        // Keep the SVG valid UTF-8 whatever the label: other bytes become '?', as in the raster.
        out += (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) ? '?' : c;
    }
  }
  return out;
}

std::string opacity(const char* attribute, double a) {
  if (a >= 1.0) return "";
  return std::string(" ") + attribute + "=\"" + num(a) + "\"";
}

struct SvgWriter {
  std::string& out;

  void operator()(const Polyline& l) {
    if (l.points.size() < 2) return;
    out += "<polyline fill=\"none\" stroke=\"" + rgb(l.color) + "\"" + opacity("stroke-opacity", l.color.a) +
           " stroke-width=\"" + num(l.width) + "\" stroke-linejoin=\"round\" stroke-linecap=\"round\"";
    if (l.dash > 0.0 && l.gap > 0.0) out += " stroke-dasharray=\"" + num(l.dash) + " " + num(l.gap) + "\"";
    out += " points=\"";
    for (std::size_t i = 0; i < l.points.size(); ++i) {
      if (i > 0) out += ' ';
      out += num(l.points[i].x()) + "," + num(l.points[i].y());
    }
    out += "\"/>\n";
  }

  void operator()(const Rect& r) {
    out += "<rect x=\"" + num(r.x) + "\" y=\"" + num(r.y) + "\" width=\"" + num(r.w) + "\" height=\"" + num(r.h) + "\"";
    out += r.fill.a > 0.0 ? " fill=\"" + rgb(r.fill) + "\"" + opacity("fill-opacity", r.fill.a) : std::string(" fill=\"none\"");
    if (r.stroke_width > 0.0) {
      out += " stroke=\"" + rgb(r.stroke) + "\"" + opacity("stroke-opacity", r.stroke.a) + " stroke-width=\"" + num(r.stroke_width) + "\"";
    }
    out += "/>\n";
  }

  void operator()(const Circle& c) {
    out += "<circle cx=\"" + num(c.x) + "\" cy=\"" + num(c.y) + "\" r=\"" + num(c.r) + "\" fill=\"" + rgb(c.fill) + "\"" +
           opacity("fill-opacity", c.fill.a) + "/>\n";
  }

  void operator()(const Text& t) {
    // DejaVu Sans Mono: advance 0.602 em, cap height 0.729 em; the pixel font: 6 and 7 pixels.
    const double font_size = 7.0 * t.scale / 0.729;
    const char* anchor = t.anchor == Anchor::kStart ? "start" : t.anchor == Anchor::kMiddle ? "middle" : "end";
    const double baseline_offset = 0.5 * text_height(t.scale);
    out += "<text";
    if (!t.vertical) {
      out += " x=\"" + num(t.x) + "\" y=\"" + num(t.y + baseline_offset) + "\"";
    } else {
      out += " transform=\"translate(" + num(t.x + baseline_offset) + "," + num(t.y) + ") rotate(-90)\"";
    }
    out += " font-family=\"DejaVu Sans Mono, Menlo, Consolas, monospace\" font-size=\"" + num(font_size) +
           "\" text-anchor=\"" + anchor + "\" fill=\"" + rgb(t.color) + "\"" + opacity("fill-opacity", t.color.a) + ">" +
           escape(t.text) + "</text>\n";
  }

  void operator()(const Image& image) {
    if (image.width <= 0 || image.height <= 0) return;
    out += "<image x=\"" + num(image.x) + "\" y=\"" + num(image.y) + "\" width=\"" + num(image.w) + "\" height=\"" +
           num(image.h) + "\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\" href=\"data:image/png;base64," +
           base64(encode_png(image.width, image.height, 4, image.rgba)) + "\"/>\n";
  }
};

}  // namespace

std::string to_svg(const Figure& figure) {
  std::string out;
  out += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(figure.width) + "\" height=\"" +
         std::to_string(figure.height) + "\" viewBox=\"0 0 " + std::to_string(figure.width) + " " +
         std::to_string(figure.height) + "\">\n";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"" + rgb(figure.background) + "\"/>\n";
  SvgWriter writer{out};
  for (const Item& item : figure.items) std::visit(writer, item);
  out += "</svg>\n";
  return out;
}

}  // namespace tether::figure
