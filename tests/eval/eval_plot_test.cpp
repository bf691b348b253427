// The evaluation figure: valid PNG (decoded back with zlib when available) and SVG, with a map
// and challenge intervals; and the PNG encoder's deflate on its own.
#include <tether/eval.hpp>

#include "figure.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#ifdef TETHER_TEST_HAVE_ZLIB
#include <zlib.h>
#endif

namespace tether {
namespace {

namespace fs = std::filesystem;

std::vector<std::uint8_t> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}

#ifdef TETHER_TEST_HAVE_ZLIB
std::vector<std::uint8_t> inflate_all(const std::vector<std::uint8_t>& z, std::size_t expected_size) {
  std::vector<std::uint8_t> out(expected_size + 16);
  uLongf size = static_cast<uLongf>(out.size());
  const int rc = uncompress(out.data(), &size, z.data(), static_cast<uLong>(z.size()));
  EXPECT_EQ(rc, Z_OK);
  out.resize(size);
  return out;
}

TEST(Deflate, RoundTripsThroughZlib) {
  std::mt19937 rng(3);
  std::vector<std::uint8_t> data;
  for (int i = 0; i < 200000; ++i) data.push_back(static_cast<std::uint8_t>(i % 7 == 0 ? rng() : (i / 1000) % 3));
  for (int i = 0; i < 100000; ++i) data.push_back(255);
  const auto z = figure::zlib_compress(data);
  EXPECT_LT(z.size(), data.size() / 3);
  EXPECT_EQ(inflate_all(z, data.size()), data);
  EXPECT_EQ(inflate_all(figure::zlib_compress({}), 0), std::vector<std::uint8_t>{});
  EXPECT_EQ(inflate_all(figure::zlib_compress({42}), 1), std::vector<std::uint8_t>{42});
}
#endif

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

TEST(Plot, WritesAValidPng) {
  const Scene scene = make_scene();
  ASSERT_EQ(scene.report.corruption.count, 1u);
  const fs::path path = fs::temp_directory_path() / ("tether_eval_plot_" + std::to_string(::getpid()) + ".png");
  PlotSettings settings;
  settings.title = "unit test";
  settings.map = &scene.map;
  settings.intervals = scene.intervals;
  settings.width_px = 900;
  ASSERT_TRUE(write_eval_plot(path.string(), scene.report, settings).is_ok());
  const auto png = read_bytes(path);
  ASSERT_GT(png.size(), 1000u);
  const std::uint8_t signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  ASSERT_TRUE(std::equal(signature, signature + 8, png.begin()));
  ASSERT_EQ(std::string(png.begin() + 12, png.begin() + 16), "IHDR");
  const std::uint32_t width = be32(&png[16]), height = be32(&png[20]);
  EXPECT_EQ(width, 900u);
  EXPECT_GT(height, 600u);
  EXPECT_EQ(png[24], 8);  // bit depth
  EXPECT_EQ(png[25], 2);  // RGB
  // Walk the chunks: IDAT then IEND, and the image data inflates to one filter byte plus a row per line.
  std::size_t at = 8;
  std::vector<std::uint8_t> idat;
  std::string last;
  while (at + 12 <= png.size()) {
    const std::uint32_t length = be32(&png[at]);
    last = std::string(png.begin() + static_cast<std::ptrdiff_t>(at + 4), png.begin() + static_cast<std::ptrdiff_t>(at + 8));
    if (last == "IDAT") idat.insert(idat.end(), png.begin() + static_cast<std::ptrdiff_t>(at + 8), png.begin() + static_cast<std::ptrdiff_t>(at + 8 + length));
    at += 12 + length;
  }
  EXPECT_EQ(last, "IEND");
  EXPECT_EQ(at, png.size());
#ifdef TETHER_TEST_HAVE_ZLIB
  const std::size_t raw_size = (width * 3 + 1) * height;
  const auto raw = inflate_all(idat, raw_size);
  ASSERT_EQ(raw.size(), raw_size);
  // Not blank: the trajectory's blue is there.
  std::size_t blue = 0;
  for (std::size_t i = 0; i + 2 < raw.size(); ++i) {
    if (raw[i] < 60 && raw[i + 1] > 80 && raw[i + 1] < 130 && raw[i + 2] > 170) ++blue;
  }
  EXPECT_GT(blue, 500u);
#endif
  fs::remove(path);
}

TEST(Plot, WritesSvgAndRejectsOtherExtensions) {
  const Scene scene = make_scene();
  const fs::path path = fs::temp_directory_path() / ("tether_eval_plot_" + std::to_string(::getpid()) + ".svg");
  PlotSettings settings;
  settings.map = &scene.map;
  settings.intervals = scene.intervals;
  ASSERT_TRUE(write_eval_plot(path.string(), scene.report, settings).is_ok());
  const auto bytes = read_bytes(path);
  const std::string svg(bytes.begin(), bytes.end());
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find("<polyline"), std::string::npos);
  EXPECT_NE(svg.find("data:image/png;base64,"), std::string::npos);  // the map density
  EXPECT_NE(svg.find("blackout"), std::string::npos);                // the intervals' legend
  fs::remove(path);
  EXPECT_EQ(write_eval_plot("/tmp/plot.jpg", scene.report, settings).code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(write_eval_plot("/no/such/folder/plot.png", scene.report, settings).code(), Status::Code::kIoError);
  EXPECT_EQ(write_eval_plot("/tmp/plot.png", EvalReport{}, settings).code(), Status::Code::kInvalidArgument);
}

}  // namespace
}  // namespace tether
