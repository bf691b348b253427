// The evaluation figure: a PNG read back by Cairo (through libpng) with the trajectory's colour
// and text in it, an SVG and a PDF with their structure, and bad paths refused; and the figure's
// text handling on its own.
#include <tether/engine/eval.hpp>

#include "figure.hpp"

#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <random>

namespace tether {
namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

fs::path temp_file(const std::string& extension) {
  return fs::temp_directory_path() / ("tether_eval_plot_" + std::to_string(::getpid()) + extension);
}

// The pixels of a PNG as 0xRRGGBB, decoded by libpng through Cairo.
struct Pixels {
  int width = 0, height = 0;
  std::vector<std::uint32_t> rgb;
  std::uint32_t at(int x, int y) const { return rgb[static_cast<std::size_t>(y) * width + x]; }
};

Pixels read_png(const fs::path& path) {
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(cairo_image_surface_create_from_png(path.c_str()),
                                                                             cairo_surface_destroy);
  Pixels out;
  EXPECT_EQ(cairo_surface_status(surface.get()), CAIRO_STATUS_SUCCESS) << path;
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) return out;
  out.width = cairo_image_surface_get_width(surface.get());
  out.height = cairo_image_surface_get_height(surface.get());
  const int stride = cairo_image_surface_get_stride(surface.get());
  const unsigned char* data = cairo_image_surface_get_data(surface.get());
  for (int y = 0; y < out.height; ++y) {
    const auto* row = reinterpret_cast<const std::uint32_t*>(data + static_cast<std::ptrdiff_t>(y) * stride);
    for (int x = 0; x < out.width; ++x) out.rgb.push_back(row[x] & 0xFFFFFF);
  }
  return out;
}

// A looping route of 60 s with one corrupted stretch, a square room as the map, three intervals.
struct Scene {
  EvalReport report;
  PointCloud map;
  std::vector<ChallengeInterval> intervals;
};

Scene make_scene() {
  std::vector<ReferencePose> ref, est;
  for (int i = 0; i <= 600; ++i) {
    const double t = 100.0 + 0.1 * i;
    ReferencePose p;
    p.stamp = t;
    p.T_world_imu.translation() = Vector3(12.0 * std::cos(0.1 * i * 0.1), 8.0 * std::sin(0.2 * i * 0.1), 0.0);
    ref.push_back(p);
    ReferencePose q = p;
    const double drift = (i > 250 && i < 350) ? 3.0 * std::sin((i - 250) * M_PI / 100.0) : 0.1 * std::sin(0.3 * i);
    q.T_world_imu.translation() += Vector3(drift, 0.5 * drift, 0.0);
    est.push_back(q);
  }
  Scene scene;
  auto report = evaluate_trajectories(ref, est, {});
  EXPECT_TRUE(report.is_ok());
  scene.report = report.value();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-15.0f, 15.0f);
  for (int i = 0; i < 20000; ++i) {
    const float a = u(rng);
    scene.map.points.emplace_back(a, i % 2 ? 11.0f : -11.0f, 0.0f);
    scene.map.points.emplace_back(i % 2 ? 15.0f : -15.0f, a * 0.73f, 0.0f);
  }
  scene.intervals = {{105.0, 112.0, "quick motion"}, {125.0, 128.0, "blackout"}, {140.0, 150.0, "quick motion"}};
  return scene;
}

TEST(Plot, WritesAPngWithTheTrajectoryAndItsText) {
  const Scene scene = make_scene();
  ASSERT_EQ(scene.report.corruption.count, 1u);
  const fs::path path = temp_file(".png");
  PlotSettings settings;
  settings.title = "unit test";
  settings.map = &scene.map;
  settings.intervals = scene.intervals;
  settings.width_px = 900;
  ASSERT_TRUE(write_eval_plot(path.string(), scene.report, settings).is_ok());
  const Pixels png = read_png(path);
  EXPECT_EQ(png.width, 900);
  EXPECT_GT(png.height, 600);
  // The estimate's blue (and its anti-aliased edge) is there, and so is dark text in the title
  // line, left-aligned at the margin.
  std::size_t blue = 0;
  for (const std::uint32_t c : png.rgb) {
    const int r = c >> 16, g = (c >> 8) & 0xFF, b = c & 0xFF;
    blue += (r < 60 && g > 80 && g < 130 && b > 170) ? 1 : 0;
  }
  EXPECT_GT(blue, 500u);
  std::size_t title_ink = 0, right_of_title = 0;
  for (int y = 15; y < 45; ++y) {
    for (int x = 0; x < png.width; ++x) {
      const std::uint32_t c = png.at(x, y);
      const bool dark = (c >> 16) < 80 && ((c >> 8) & 0xFF) < 80 && (c & 0xFF) < 80;
      (x < png.width / 2 ? title_ink : right_of_title) += dark ? 1 : 0;
    }
  }
  EXPECT_GT(title_ink, 100u);
  EXPECT_EQ(right_of_title, 0u);
  fs::remove(path);
}

TEST(Plot, WritesSvgAndPdfAndRejectsOtherPaths) {
  const Scene scene = make_scene();
  PlotSettings settings;
  settings.map = &scene.map;
  settings.intervals = scene.intervals;
  const fs::path svg_path = temp_file(".svg");
  ASSERT_TRUE(write_eval_plot(svg_path.string(), scene.report, settings).is_ok());
  const std::string svg = read_text(svg_path);
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find("<path"), std::string::npos);                                    // lines, stroked as vectors
  EXPECT_NE(svg.find("<image"), std::string::npos);                                   // the map density
  EXPECT_NE(svg.find("<symbol overflow=\"visible\" id=\"glyph"), std::string::npos);  // text as glyph outlines
  fs::remove(svg_path);

  const fs::path pdf_path = temp_file(".PDF");
  ASSERT_TRUE(write_eval_plot(pdf_path.string(), scene.report, settings).is_ok());
  const std::string pdf = read_text(pdf_path);
  EXPECT_EQ(pdf.rfind("%PDF-", 0), 0u);
  EXPECT_NE(pdf.find("%%EOF"), std::string::npos);
  fs::remove(pdf_path);

  EXPECT_EQ(write_eval_plot("/tmp/plot.jpg", scene.report, settings).code(), Status::Code::kInvalidArgument);
  for (const char* unwritable : {"/no/such/folder/plot.png", "/no/such/folder/plot.svg", "/no/such/folder/plot.pdf"}) {
    const Status s = write_eval_plot(unwritable, scene.report, settings);
    EXPECT_EQ(s.code(), Status::Code::kIoError) << unwritable << ": " << s.to_string();
    EXPECT_NE(s.message().find(unwritable), std::string::npos) << s.message();
  }
  EXPECT_EQ(write_eval_plot("/tmp/plot.png", EvalReport{}, settings).code(), Status::Code::kInvalidArgument);
}

TEST(Figure, TextIsMeasuredAndBadBytesDoNotStopTheDrawing) {
  EXPECT_GT(figure::text_width("Translation error", 15.0), figure::text_width("error", 15.0));
  EXPECT_NEAR(figure::text_width("error", 30.0), 2.0 * figure::text_width("error", 15.0), 1.0);
  EXPECT_GT(figure::text_width("bold", 15.0, true), figure::text_width("bold", 15.0, false));
  // A label with a byte that is not UTF-8 is drawn with '?', and what follows it is drawn too.
  figure::Figure fig;
  fig.width = 200;
  fig.height = 100;
  figure::Text label;
  label.x = 10;
  label.y = 30;
  label.text = "bad \xff byte";
  fig.items.emplace_back(label);
  figure::Rect after;
  after.x = 100;
  after.y = 60;
  after.w = 50;
  after.h = 30;
  after.fill = figure::Color{1.0, 0.0, 0.0, 1.0};
  fig.items.emplace_back(after);
  const fs::path path = temp_file("_text.png");
  ASSERT_TRUE(figure::write_figure(fig, path.string()).is_ok());
  const Pixels png = read_png(path);
  ASSERT_EQ(png.width, 200);
  EXPECT_EQ(png.at(125, 75), 0xFF0000u);
  std::size_t ink = 0;
  for (int y = 15; y < 45; ++y) {
    for (int x = 0; x < 200; ++x) ink += png.at(x, y) != 0xFFFFFFu ? 1 : 0;
  }
  EXPECT_GT(ink, 50u);
  fs::remove(path);
}

}  // namespace
}  // namespace tether
