// The evaluation figure: the trajectories from above over the map, and the translation error
// over time with the corruption threshold, the corrupted episodes and the challenge intervals.
#include "figure.hpp"

#include <tether/engine/eval.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

namespace tether {
namespace {

using figure::Anchor;
using figure::Color;
using figure::Figure;
using figure::Polyline;
using figure::Rect;
using figure::Text;

const Color kBlack{0.0, 0.0, 0.0};
const Color kAxis{0.15, 0.15, 0.15};
const Color kGrid{0.88, 0.88, 0.88};
const Color kReference{0.25, 0.25, 0.25};
const Color kEstimate{0.12, 0.40, 0.75};
const Color kCorrupted{0.84, 0.15, 0.16};
const Color kStart{0.10, 0.60, 0.20};
const Color kMap{0.35, 0.35, 0.40};
// Interval shades; red and blue stay for corruption and the estimate.
// The estimate by status: blue on the map, green off it, orange degraded, purple lost (red is
// for corrupted stretches, drawn over them).
Color status_color(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kTrackingOnMap: return kEstimate;
    case TrackingStatus::kTrackingOffMap: return Color{0.15, 0.62, 0.45};
    case TrackingStatus::kDegraded: return Color{0.95, 0.55, 0.05};
    case TrackingStatus::kLost: return Color{0.55, 0.20, 0.70};
    default: return Color{0.5, 0.5, 0.5};
  }
}
const Color kIntervalColors[] = {{1.00, 0.60, 0.10}, {0.30, 0.70, 0.30}, {0.60, 0.40, 0.80}, {0.55, 0.35, 0.25},
                                 {0.90, 0.45, 0.70}, {0.60, 0.60, 0.15}, {0.10, 0.70, 0.80}, {0.50, 0.50, 0.50}};

constexpr double kTextSize = 15.0;   ///< [px] labels, ticks, legend
constexpr double kTitleSize = 22.0;  ///< [px]

std::string printf_string(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

std::string number_text(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  std::string s = buffer;
  if (s == "-0" || s.rfind("-0.", 0) == 0) {
    if (std::abs(value) < 0.5 * std::pow(10.0, -decimals)) s = s.substr(1);
  }
  return s;
}

// A 1-2-5 step that divides `range` into about `target` intervals.
double nice_step(double range, double target) {
  if (!(range > 0.0)) return 1.0;
  const double raw = range / std::max(1.0, target);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / magnitude;
  const double unit = norm < 1.5 ? 1.0 : norm < 3.5 ? 2.0 : norm < 7.5 ? 5.0 : 10.0;
  return unit * magnitude;
}

int step_decimals(double step) { return std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9))); }

std::vector<double> ticks(double lo, double hi, double step) {
  std::vector<double> out;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step) out.push_back(v);
  return out;
}

// Data coordinates to pixels in a plot rectangle (y up in data, down on the page).
struct Frame {
  double x0 = 0, y0 = 0, w = 1, h = 1;            ///< plot area [px]
  double lo_x = 0, hi_x = 1, lo_y = 0, hi_y = 1;  ///< data range
  double px(double x) const { return x0 + (x - lo_x) / (hi_x - lo_x) * w; }
  double py(double y) const { return y0 + h - (y - lo_y) / (hi_y - lo_y) * h; }
};

void add_text(Figure& fig, double x, double y, std::string text, double size = kTextSize, Anchor anchor = Anchor::kStart,
              bool vertical = false, Color color = kBlack) {
  Text t;
  t.x = x;
  t.y = y;
  t.text = std::move(text);
  t.size = size;
  t.bold = size >= kTitleSize;
  t.anchor = anchor;
  t.vertical = vertical;
  t.color = color;
  fig.items.emplace_back(std::move(t));
}

void add_line(Figure& fig, std::vector<Eigen::Vector2d> points, Color color, double width, double dash = 0.0, double gap = 0.0) {
  Polyline l;
  l.points = std::move(points);
  l.color = color;
  l.width = width;
  l.dash = dash;
  l.gap = gap;
  fig.items.emplace_back(std::move(l));
}

void add_rect(Figure& fig, double x, double y, double w, double h, Color fill, Color stroke = {}, double stroke_width = 0.0) {
  Rect r;
  r.x = x;
  r.y = y;
  r.w = w;
  r.h = h;
  r.fill = fill;
  r.stroke = stroke;
  r.stroke_width = stroke_width;
  fig.items.emplace_back(r);
}

// Drops points closer than a third of a pixel to the last one kept: same picture, smaller files.
std::vector<Eigen::Vector2d> decimate(const std::vector<Eigen::Vector2d>& points) {
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector2d& p : points) {
    if (out.empty() || (p - out.back()).squaredNorm() > 0.1) out.push_back(p);
  }
  if (out.size() == 1 && points.size() > 1) out.push_back(points.back());
  return out;
}

// Gridlines, frame, ticks and tick labels of a plot area.
void add_axes(Figure& fig, const Frame& f, double step_x, double step_y, const std::string& label_x, const std::string& label_y) {
  const auto tx = ticks(f.lo_x, f.hi_x, step_x);
  const auto ty = ticks(f.lo_y, f.hi_y, step_y);
  for (double v : tx) add_line(fig, {{f.px(v), f.y0}, {f.px(v), f.y0 + f.h}}, kGrid, 1.0);
  for (double v : ty) add_line(fig, {{f.x0, f.py(v)}, {f.x0 + f.w, f.py(v)}}, kGrid, 1.0);
  const int dx = step_decimals(step_x), dy = step_decimals(step_y);
  for (double v : tx) {
    add_line(fig, {{f.px(v), f.y0 + f.h}, {f.px(v), f.y0 + f.h + 6}}, kAxis, 1.5);
    add_text(fig, f.px(v), f.y0 + f.h + 20, number_text(v, dx), kTextSize, Anchor::kMiddle);
  }
  for (double v : ty) {
    add_line(fig, {{f.x0 - 6, f.py(v)}, {f.x0, f.py(v)}}, kAxis, 1.5);
    add_text(fig, f.x0 - 10, f.py(v), number_text(v, dy), kTextSize, Anchor::kEnd);
  }
  add_text(fig, f.x0 + 0.5 * f.w, f.y0 + f.h + 48, label_x, kTextSize, Anchor::kMiddle);
  add_text(fig, f.x0 - 82, f.y0 + 0.5 * f.h, label_y, kTextSize, Anchor::kMiddle, true);
}

void add_frame(Figure& fig, const Frame& f) { add_rect(fig, f.x0, f.y0, f.w, f.h, Color{0, 0, 0, 0}, kAxis, 1.5); }

struct LegendEntry {
  enum Kind { kLine, kDashed, kPatch, kDot } kind = kLine;
  Color color;
  std::string label;
};

struct LegendLayout {
  double w = 0.0, h = 0.0;
  std::vector<Eigen::Vector2d> offsets;  ///< of each entry from the box's top-left
};

constexpr double kLegendPad = 10.0, kLegendRow = 24.0, kLegendSwatch = 30.0;

// Entries flow left to right in rows no wider than max_width.
LegendLayout layout_legend(const std::vector<LegendEntry>& entries, double max_width) {
  LegendLayout layout;
  double x = kLegendPad, y = kLegendPad, widest = 0.0;
  for (const LegendEntry& e : entries) {
    const double w = kLegendSwatch + 8.0 + figure::text_width(e.label, kTextSize);
    if (x > kLegendPad && x + w + kLegendPad > max_width) {
      x = kLegendPad;
      y += kLegendRow;
    }
    layout.offsets.emplace_back(x, y);
    x += w + 22.0;
    widest = std::max(widest, x - 22.0);
  }
  layout.w = widest + kLegendPad;
  layout.h = y + kLegendRow - 4.0 + kLegendPad;
  return layout;
}

void add_legend(Figure& fig, const std::vector<LegendEntry>& entries, const LegendLayout& layout, double x, double y) {
  add_rect(fig, x, y, layout.w, layout.h, Color{1, 1, 1, 0.88}, Color{0.6, 0.6, 0.6}, 1.0);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const LegendEntry& e = entries[i];
    const double ex = x + layout.offsets[i].x();
    const double ey = y + layout.offsets[i].y() + 0.5 * (kLegendRow - 4.0);
    switch (e.kind) {
      case LegendEntry::kLine: add_line(fig, {{ex, ey}, {ex + kLegendSwatch, ey}}, e.color, 3.0); break;
      case LegendEntry::kDashed: add_line(fig, {{ex, ey}, {ex + kLegendSwatch, ey}}, e.color, 2.5, 7.0, 4.0); break;
      case LegendEntry::kPatch: add_rect(fig, ex, ey - 8.0, kLegendSwatch, 16.0, e.color, Color{0.5, 0.5, 0.5, 0.8}, 1.0); break;
      case LegendEntry::kDot: {
        figure::Circle c;
        c.x = ex + 0.5 * kLegendSwatch;
        c.y = ey;
        c.r = 6.0;
        c.fill = e.color;
        fig.items.emplace_back(c);
        break;
      }
    }
    add_text(fig, ex + kLegendSwatch + 8.0, ey, e.label);
  }
}

// The map's points per pixel of the plot area, as a grey density with transparency.
figure::Image map_density(const PointCloud& map, const Frame& f, int axis_a, int axis_b) {
  figure::Image image;
  image.x = f.x0;
  image.y = f.y0;
  image.w = f.w;
  image.h = f.h;
  image.width = std::max(1, static_cast<int>(std::round(f.w)));
  image.height = std::max(1, static_cast<int>(std::round(f.h)));
  std::vector<std::uint32_t> counts(static_cast<std::size_t>(image.width) * image.height, 0);
  for (const Eigen::Vector3f& p : map.points) {
    const double u = (p[axis_a] - f.lo_x) / (f.hi_x - f.lo_x) * image.width;
    const double v = (f.hi_y - p[axis_b]) / (f.hi_y - f.lo_y) * image.height;
    if (!(u >= 0.0 && v >= 0.0 && u < image.width && v < image.height)) continue;
    ++counts[static_cast<std::size_t>(v) * image.width + static_cast<std::size_t>(u)];
  }
  std::vector<std::uint32_t> nonzero;
  for (std::uint32_t c : counts) {
    if (c > 0) nonzero.push_back(c);
  }
  double high = 1.0;
  if (!nonzero.empty()) {
    const std::size_t k = nonzero.size() * 95 / 100;
    std::nth_element(nonzero.begin(), nonzero.begin() + static_cast<std::ptrdiff_t>(k), nonzero.end());
    high = std::max<double>(1.0, nonzero[k]);
  }
  image.rgba.assign(counts.size() * 4, 0);
  for (std::size_t i = 0; i < counts.size(); ++i) {
    if (counts[i] == 0) continue;
    const double level = std::min(1.0, std::log1p(counts[i]) / std::log1p(high));
    image.rgba[i * 4 + 0] = static_cast<std::uint8_t>(kMap.r * 255);
    image.rgba[i * 4 + 1] = static_cast<std::uint8_t>(kMap.g * 255);
    image.rgba[i * 4 + 2] = static_cast<std::uint8_t>(kMap.b * 255);
    image.rgba[i * 4 + 3] = static_cast<std::uint8_t>(std::lround(255.0 * (0.15 + 0.55 * level)));
  }
  return image;
}

const char* axis_name(int axis) { return axis == 0 ? "x" : axis == 1 ? "y" : "z"; }

struct Layout {
  double margin_left = 110.0, margin_right = 30.0;
  Frame top, bottom;
  int height = 0;
};

void add_top_view(Figure& fig, const EvalReport& report, const PlotSettings& settings, Frame& f) {
  // The plane of the two axes along which the reference extends most (x-y for a z-up map).
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (const Isometry3& T : report.T_world_ref) {
    lo = lo.cwiseMin(T.translation());
    hi = hi.cwiseMax(T.translation());
  }
  const Eigen::Vector3d extent = hi - lo;
  int drop = 2;
  if (extent.x() < extent[drop]) drop = 0;
  if (extent.y() < extent[drop]) drop = 1;
  const int a = drop == 0 ? 1 : 0;
  const int b = drop == 2 ? 1 : 2;

  std::vector<Eigen::Vector2d> ref, est;
  for (const Isometry3& T : report.T_world_ref) ref.emplace_back(T.translation()[a], T.translation()[b]);
  for (const Isometry3& T : report.T_world_est) est.emplace_back(T.translation()[a], T.translation()[b]);
  Eigen::Vector2d blo = ref.front(), bhi = ref.front();
  for (const auto* points : {&ref, &est}) {
    for (const Eigen::Vector2d& p : *points) {
      blo = blo.cwiseMin(p);
      bhi = bhi.cwiseMax(p);
    }
  }
  Eigen::Vector2d range = (bhi - blo).cwiseMax(Eigen::Vector2d::Constant(1.0));
  Eigen::Vector2d centre = 0.5 * (blo + bhi);
  range *= 1.08;
  // Equal scales on both axes: widen whichever range is short for the plot area's shape.
  const double metres_per_px = std::max(range.x() / f.w, range.y() / f.h);
  f.lo_x = centre.x() - 0.5 * metres_per_px * f.w;
  f.hi_x = centre.x() + 0.5 * metres_per_px * f.w;
  f.lo_y = centre.y() - 0.5 * metres_per_px * f.h;
  f.hi_y = centre.y() + 0.5 * metres_per_px * f.h;
  const double step = nice_step(f.hi_x - f.lo_x, f.w / 120.0);
  add_axes(fig, f, step, step, std::string(axis_name(a)) + " [m]", std::string(axis_name(b)) + " [m]");

  if (settings.map && !settings.map->empty()) fig.items.emplace_back(map_density(*settings.map, f, a, b));

  auto to_px = [&f](const std::vector<Eigen::Vector2d>& points, std::size_t from, std::size_t to) {
    std::vector<Eigen::Vector2d> out;
    for (std::size_t i = from; i <= to && i < points.size(); ++i) out.emplace_back(f.px(points[i].x()), f.py(points[i].y()));
    return decimate(out);
  };
  add_line(fig, to_px(ref, 0, ref.size() - 1), kReference, 2.0, 8.0, 5.0);
  const bool by_status = settings.est_status.size() == est.size() && !est.empty();
  if (by_status) {
    // Runs of one status, each joined to the next pose so that the line has no gaps.
    for (std::size_t i = 0; i < est.size();) {
      std::size_t j = i;
      while (j + 1 < est.size() && settings.est_status[j + 1] == settings.est_status[i]) ++j;
      auto points = to_px(est, i, std::min(j + 1, est.size() - 1));
      if (points.size() == 1) points.push_back(points.front() + Eigen::Vector2d(0.5, 0.0));
      add_line(fig, std::move(points), status_color(settings.est_status[i]), 2.0);
      i = j + 1;
    }
  } else {
    add_line(fig, to_px(est, 0, est.size() - 1), kEstimate, 2.0);
  }
  // The corrupted stretches of the estimate, from the first bad pose to the first good one.
  const std::vector<double>& stamps = report.stamps;
  for (const CorruptionEpisode& e : report.corruption.episodes) {
    const auto first = std::lower_bound(stamps.begin(), stamps.end(), e.start_s) - stamps.begin();
    const auto last = std::lower_bound(stamps.begin(), stamps.end(), e.end_s) - stamps.begin();
    auto points = to_px(est, static_cast<std::size_t>(first), static_cast<std::size_t>(last));
    if (points.size() == 1) points.push_back(points.front() + Eigen::Vector2d(0.5, 0.0));
    add_line(fig, std::move(points), kCorrupted, 3.0);
  }
  figure::Circle start;
  start.x = f.px(ref.front().x());
  start.y = f.py(ref.front().y());
  start.r = 6.0;
  start.fill = kStart;
  fig.items.emplace_back(start);
  add_frame(fig, f);

  std::vector<LegendEntry> entries = {{LegendEntry::kDashed, kReference, settings.ref_label}};
  if (by_status) {
    for (TrackingStatus status :
         {TrackingStatus::kTrackingOnMap, TrackingStatus::kTrackingOffMap, TrackingStatus::kDegraded, TrackingStatus::kLost}) {
      if (std::find(settings.est_status.begin(), settings.est_status.end(), status) != settings.est_status.end()) {
        entries.push_back({LegendEntry::kLine, status_color(status), settings.est_label + ": " + to_string(status)});
      }
    }
  } else {
    entries.push_back({LegendEntry::kLine, kEstimate, settings.est_label});
  }
  if (report.corruption.count > 0) {
    entries.push_back(
        {LegendEntry::kLine, kCorrupted, "corrupted (> " + printf_string("%g", report.settings.corruption.threshold_m) + " m)"});
  }
  if (settings.map && !settings.map->empty()) entries.push_back({LegendEntry::kPatch, Color{kMap.r, kMap.g, kMap.b, 0.5}, "map"});
  entries.push_back({LegendEntry::kDot, kStart, "start"});
  const LegendLayout layout = layout_legend(entries, 0.45 * f.w);
  // The corner that hides the fewest trajectory points.
  const double inset = 10.0;
  const Eigen::Vector2d corners[] = {{f.x0 + f.w - layout.w - inset, f.y0 + inset},
                                     {f.x0 + inset, f.y0 + inset},
                                     {f.x0 + f.w - layout.w - inset, f.y0 + f.h - layout.h - inset},
                                     {f.x0 + inset, f.y0 + f.h - layout.h - inset}};
  std::size_t best = 0, best_hidden = static_cast<std::size_t>(-1);
  for (std::size_t c = 0; c < 4; ++c) {
    std::size_t hidden = 0;
    for (const auto* points : {&ref, &est}) {
      for (const Eigen::Vector2d& p : *points) {
        const double x = f.px(p.x()), y = f.py(p.y());
        if (x >= corners[c].x() && x <= corners[c].x() + layout.w && y >= corners[c].y() && y <= corners[c].y() + layout.h)
          ++hidden;
      }
    }
    if (hidden < best_hidden) {
      best = c;
      best_hidden = hidden;
    }
  }
  add_legend(fig, entries, layout, corners[best].x(), corners[best].y());
}

void add_error_over_time(Figure& fig, const EvalReport& report, const PlotSettings& settings, Frame& f) {
  const double t0 = report.ref_start_s;
  std::vector<double> t(report.stamps.size());
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = report.stamps[i] - t0;
  f.lo_x = t.front();
  f.hi_x = t.back();
  if (!(f.hi_x > f.lo_x)) {
    f.lo_x -= 0.5;
    f.hi_x += 0.5;
  }
  const double threshold = report.settings.corruption.threshold_m;

  std::vector<LegendEntry> entries = {
      {LegendEntry::kLine, kEstimate, std::string("APE translation (align ") + to_string(report.settings.align) + ")"},
      {LegendEntry::kDashed, kCorrupted, "corruption threshold " + printf_string("%g", threshold) + " m"}};
  if (report.corruption.count > 0)
    entries.push_back({LegendEntry::kPatch, Color{kCorrupted.r, kCorrupted.g, kCorrupted.b, 0.18}, "corrupted"});
  std::map<std::string, Color> label_colors;
  for (const ChallengeInterval& interval : settings.intervals) {
    const std::string label = interval.label.empty() ? "challenge" : interval.label;
    if (label_colors.count(label)) continue;
    const Color c = kIntervalColors[label_colors.size() % (sizeof(kIntervalColors) / sizeof(kIntervalColors[0]))];
    label_colors[label] = Color{c.r, c.g, c.b, 0.25};
    entries.push_back({LegendEntry::kPatch, label_colors[label], label});
  }
  const LegendLayout layout = layout_legend(entries, 0.75 * f.w);

  // Room above the data for the legend.
  const double top_data = std::max(report.ape.translation.max, threshold) * 1.05;
  const double free_fraction = std::max(0.3, (f.h - layout.h - 20.0) / f.h);
  f.lo_y = 0.0;
  f.hi_y = top_data / free_fraction;
  const double step_x = nice_step(f.hi_x - f.lo_x, f.w / 120.0);
  const double step_y = nice_step(f.hi_y - f.lo_y, f.h / 60.0);
  const std::string time_label =
      t0 == 0.0 ? std::string("time [s]") : "time since the reference's first stamp " + printf_string("%.3f", t0) + " [s]";
  add_axes(fig, f, step_x, step_y, time_label, "APE translation [m]");

  auto shade = [&](double from, double to, Color color) {
    const double a = std::max(from, f.lo_x), b = std::min(to, f.hi_x);
    if (b < a) return;
    add_rect(fig, f.px(a), f.y0, std::max(1.0, f.px(b) - f.px(a)), f.h, color);
  };
  for (const ChallengeInterval& interval : settings.intervals) {
    shade(interval.start_s - t0, interval.end_s - t0, label_colors[interval.label.empty() ? "challenge" : interval.label]);
  }
  for (const CorruptionEpisode& e : report.corruption.episodes) {
    shade(e.start_s - t0, e.end_s - t0, Color{kCorrupted.r, kCorrupted.g, kCorrupted.b, 0.18});
  }
  add_line(fig, {{f.x0, f.py(threshold)}, {f.x0 + f.w, f.py(threshold)}}, kCorrupted, 1.5, 8.0, 5.0);
  std::vector<Eigen::Vector2d> points;
  for (std::size_t i = 0; i < t.size(); ++i) points.emplace_back(f.px(t[i]), f.py(report.ape.translation_m[i]));
  add_line(fig, decimate(points), kEstimate, 1.6);
  add_frame(fig, f);
  add_legend(fig, entries, layout, f.x0 + f.w - layout.w - 10.0, f.y0 + 10.0);
}

std::string subtitle(const EvalReport& r) {
  char buffer[512];
  const int n = std::snprintf(buffer, sizeof(buffer), "APE rmse %.3f m, max %.3f m (align %s)", r.ape.translation.rmse,
                              r.ape.translation.max, to_string(r.settings.align));
  std::string s(buffer, static_cast<std::size_t>(std::max(0, n)));
  if (r.rpe_status.is_ok()) {
    std::snprintf(buffer, sizeof(buffer), " | RPE rmse %.3f m (delta %g %s)", r.rpe.translation.rmse, r.settings.rpe.delta,
                  to_string(r.settings.rpe.unit));
    s += buffer;
  }
  std::snprintf(buffer, sizeof(buffer), " | corruptions %zu (%.1f s)", r.corruption.count, r.corruption.time_corrupted_s);
  s += buffer;
  return s;
}

}  // namespace

Status write_eval_plot(const std::string& path, const EvalReport& report, const PlotSettings& settings) {
  std::string extension;
  if (const std::size_t dot = path.rfind('.'); dot != std::string::npos) extension = path.substr(dot + 1);
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension != "png" && extension != "svg" && extension != "pdf") {
    return Status::error(Status::Code::kInvalidArgument, path + ": the plot must be a .png, .svg or .pdf file");
  }
  if (report.stamps.empty() || report.T_world_ref.size() != report.stamps.size() ||
      report.T_world_est.size() != report.stamps.size() || report.ape.translation_m.size() != report.stamps.size()) {
    return Status::error(Status::Code::kInvalidArgument, path + ": the evaluation has no associated poses to plot");
  }

  const int width = std::clamp(settings.width_px, 700, 4000);
  Figure fig;
  fig.width = width;
  Layout layout;
  const double plot_w = width - layout.margin_left - layout.margin_right;
  Frame& top = layout.top;
  top.x0 = layout.margin_left;
  top.y0 = 112.0;
  top.w = plot_w;
  top.h = std::round(0.62 * plot_w);
  Frame& bottom = layout.bottom;
  bottom.x0 = layout.margin_left;
  bottom.y0 = top.y0 + top.h + 102.0;
  bottom.w = plot_w;
  bottom.h = std::round(0.28 * plot_w);
  fig.height = static_cast<int>(bottom.y0 + bottom.h + 64.0);

  add_text(fig, layout.margin_left, 30.0, settings.title.empty() ? "Trajectory evaluation" : settings.title, kTitleSize);
  add_text(fig, layout.margin_left, 62.0, subtitle(report));
  add_text(fig, top.x0, top.y0 - 18.0, "Top view: " + settings.ref_label + " and " + settings.est_label);
  add_top_view(fig, report, settings, top);
  add_text(fig, bottom.x0, bottom.y0 - 18.0, "Translation error over time");
  add_error_over_time(fig, report, settings, bottom);

  return figure::write_figure(fig, path);
}

}  // namespace tether
