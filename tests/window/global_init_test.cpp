// Start-up with no initial pose through the whole pipeline: gravity and IMU state, a global
// localizer module, refinement and verification; and the refusal on a map of another place.
#include <tether/engine/host.hpp>
#include <tether/engine/pipeline.hpp>
#include <tether/source.hpp>

#include "pipeline_run.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

namespace tether {
namespace {

std::string temp_dir(const std::string& name) { return test::temp_dir("global_init", name); }

using test::run_yaml;

// outdoor_01's first seconds (the walker stands, then starts), MID-360, with a hint of 15 m
// around the start so that the search stays short in a test.
std::string outdoor_pipeline(const std::string& map_line, const std::string& mode = "tight") {
  return R"(
source: { module: sim, scenario: outdoor_01, duration: 5 }
preprocess:
  - { module: deskew }
  - { module: crop, min_range: 0.5, max_range: 60.0 }
  - { module: voxel_grid, leaf: 0.25 }
registration: { module: vgicp, resolution: 1.0 }
estimator: { mode: )" +
         mode + R"(, window: 3.0 }
global: { module: bbs2d }
init: { gravity_window: 2.0, hint: [25.0, 5.0, 15.0] }
)" + map_line;
}

TEST(GlobalInitialization, StartsTrackingWithNoInitialPose) {
  const std::string out = temp_dir("outdoor");
  auto summary = run_yaml(outdoor_pipeline(""), out);
  ASSERT_TRUE(summary) << summary.status().message();
  EXPECT_TRUE(summary->init.verified);
  EXPECT_GE(summary->init.attempts, 1u);
  EXPECT_LE(summary->init.stamp, 3.5);  // the first attempt (after the 2 s window) or the next
  ASSERT_TRUE(summary->evaluated);
  std::printf(
      "global start at %.1f s after %zu attempt(s): gravity %.0f ms, search %.0f ms, refinement %.0f ms; ATE %.3f m (max %.3f)\n",
      summary->init.stamp, summary->init.attempts, summary->init.gravity_ms, summary->init.search_ms, summary->init.refine_ms,
      summary->ate_rmse, summary->ate_max);
  EXPECT_LT(summary->ate_max, 0.5);  // every tracked pose, the first included, within 0.5 m of the truth
  EXPECT_EQ(summary->corruptions, 0u);
  EXPECT_GT(summary->status_counts["tracking_on_map"], 10u);
  std::filesystem::remove_all(out);
}

// Odometry mode has no map factors, but its start without a pose still uses the map to find
// where it is, so its trajectory is in the map's frame like the other modes'.
TEST(GlobalInitialization, OdometryModeStartsInTheMapFrame) {
  const std::string out = temp_dir("odometry");
  auto summary = run_yaml(outdoor_pipeline("", "odometry"), out);
  ASSERT_TRUE(summary) << summary.status().message();
  EXPECT_TRUE(summary->init.verified);
  ASSERT_TRUE(summary->evaluated);
  EXPECT_LT(summary->ate_max, 0.5);
  EXPECT_EQ(summary->status_counts["tracking_on_map"], 0u);  // no map factors: never "on map"
  std::filesystem::remove_all(out);
}

// indoor_easy's Kinect with bbs4d: 10 s of odometry, and the margin taken on the points on the
// map's surface (3 cm voxels). On the registration inlier fraction the right room (99.7 %) and its
// mirror across the hall (99.1 %) cannot be told apart and every attempt is refused.
TEST(GlobalInitialization, IndoorStartWithBbs4dVerifiesOnTheSurfaceTest) {
  const std::string out = temp_dir("indoor");
  const std::string pipeline = R"(
source: { module: sim, scenario: indoor_easy, duration: 12 }
preprocess:
  - { module: crop, min_range: 0.3, max_range: 6.0 }
  - { module: voxel_grid, leaf: 0.08 }
registration: { module: vgicp, resolution: 0.25 }
estimator: { mode: tight, window: 5.0 }
global: { module: bbs4d, max_points: 500 }
init: { gravity_window: 10.0, scan_span: 10.0, surface_distance: 0.03 }
)";
  auto summary = run_yaml(pipeline, out);
  ASSERT_TRUE(summary) << summary.status().message();
  EXPECT_TRUE(summary->init.verified);
  EXPECT_LE(summary->init.stamp, 11.05);  // the first attempt (after the 10 s window) or the next
  ASSERT_TRUE(summary->evaluated);
  std::printf(
      "indoor global start at %.1f s after %zu attempt(s): gravity %.0f ms, search %.0f ms, refinement %.0f ms; ATE max %.3f m\n",
      summary->init.stamp, summary->init.attempts, summary->init.gravity_ms, summary->init.search_ms, summary->init.refine_ms,
      summary->ate_max);
  EXPECT_LT(summary->ate_max, 0.5);
  EXPECT_EQ(summary->corruptions, 0u);
  std::filesystem::remove_all(out);
}

TEST(GlobalInitialization, RefusesAMapOfAnotherPlace) {
  // The map of the indoor scenario, written by the simulator.
  const std::string maps = temp_dir("maps");
  {
    ModuleHost host;
    auto info = host.find(ModuleKind::kSource, "sim");
    auto source = host.create<Source>("sim");
    ASSERT_TRUE(info && source);
    ModuleContext context;
    context.output_dir = maps;
    ASSERT_TRUE((*source)->configure(with_defaults(Config::parse("scenario: indoor_easy\nduration: 1"), info->params), context));
  }
  const std::string map = maps + "/sim/map.pcd";
  ASSERT_TRUE(std::filesystem::exists(map)) << map;
  const std::string out = temp_dir("wrong_map");
  auto summary = run_yaml(outdoor_pipeline("map: { path: " + map + " }\n") + "", out);
  ASSERT_TRUE(summary) << summary.status().message();
  EXPECT_FALSE(summary->init.verified);
  EXPECT_GE(summary->init.attempts, 1u);
  EXPECT_EQ(summary->status_counts["initializing"], summary->frames);  // no pose was ever reported
  std::filesystem::remove_all(out);
  std::filesystem::remove_all(maps);
}

}  // namespace
}  // namespace tether
