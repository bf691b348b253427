// The `lost` status: off the map for estimator.lost_after seconds where the map has been mapped.
#include <tether/engine/estimator/map_footprint.hpp>
#include <tether/engine/host.hpp>
#include <tether/engine/pipeline.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pipeline_run.hpp"

namespace tether {
namespace {

// A 10 x 10 m floor sampled every 0.1 m with a 4 x 4 m hole (an unmapped room) at [3, 7) x [3, 7).
TEST(MapFootprint, InteriorCellsWithoutTheEdgesOfTheMapOrOfItsHoles) {
  PointCloud map;
  for (double x = 0.05; x < 10.0; x += 0.1)
    for (double y = 0.05; y < 10.0; y += 0.1)
      if (!(x > 3.0 && x < 7.0 && y > 3.0 && y < 7.0)) map.points.emplace_back(x, y, 0.0);
  const MapFootprint footprint = MapFootprint::build(map, 1.0);
  EXPECT_TRUE(footprint.contains(1.5, 1.5));
  EXPECT_TRUE(footprint.contains(8.5, 5.0));
  EXPECT_TRUE(footprint.contains(1.5, 5.0));   // a cell from the hole: mapped all around
  EXPECT_FALSE(footprint.contains(5.0, 5.0));  // in the hole
  EXPECT_FALSE(footprint.contains(2.5, 5.0));  // the cells along the hole...
  EXPECT_FALSE(footprint.contains(0.5, 5.0));  // ... and the map's edge
  EXPECT_FALSE(footprint.contains(20.0, 5.0));
  EXPECT_FALSE(footprint.contains(std::nan(""), 5.0));
  EXPECT_EQ(footprint.size(), 8u * 8u - 6u * 6u);  // interior of 10 x 10 minus the hole and its rim
}

// indoor_easy's first 15 s. A start 2.5 m from where the sensor is (its first pose is at x = 3,
// y = 6.2), inside the building, still keeps most points near some map surface (the floor, the
// walls), so at the default off-map threshold (30 % inliers) it passes for on the map; at 90 %
// it does not, while the right pose keeps nearly all. That threshold makes the wrong start a
// kidnapping the tests can see.
Result<RunSummary> run_indoor(const std::string& init, const std::string& estimator, const std::string& out) {
  const std::string yaml = R"(
source: { module: sim, scenario: indoor_easy, duration: 15 }
preprocess:
  - { module: crop, min_range: 0.3, max_range: 6.0 }
  - { module: voxel_grid, leaf: 0.08 }
registration: { module: vgicp, resolution: 0.25 }
estimator: { mode: tight, window: 3.0, off_map_inlier_fraction: 0.9, )" +
                           estimator + R"( }
global: { module: bbs4d, max_points: 500 }
init: )" + init + R"(
sinks: [ { module: trajectory, path: trajectory.tum } ]
)";
  return test::run_yaml(yaml, out);
}

std::string out_dir(const std::string& name) { return test::temp_dir("lost", name); }

const std::string kWrongStart = "pose: [5.5, 6.2, 1.25, 0.0, 0.0, 0.0]";

TEST(LostStatus, AWrongStartInsideTheMapIsLostAfterTheDelay) {
  {
    const std::string out = out_dir("wrong");
    auto summary = run_indoor("{ " + kWrongStart + ", relocalize: false }", "lost_after: 2.0", out);
    ASSERT_TRUE(summary) << summary.status().message();
    ASSERT_TRUE(summary->evaluated);
    EXPECT_GT(summary->ate_rmse, 2.0) << "nothing corrects the wrong start";
    EXPECT_GT(summary->status_counts["lost"], 100u);
    EXPECT_GE(summary->status_counts["tracking_off_map"], 15u) << "the first 2 s are only off the map";
    std::filesystem::remove_all(out);
  }
  {
    const std::string out = out_dir("never");
    auto summary = run_indoor("{ " + kWrongStart + ", relocalize: false }", "lost_after: 0, lost_sigma: 0", out);
    ASSERT_TRUE(summary) << summary.status().message();
    EXPECT_EQ(summary->status_counts["lost"], 0u) << "lost_after: 0 and lost_sigma: 0 never report lost";
    std::filesystem::remove_all(out);
  }
  {
    const std::string out = out_dir("right");
    auto summary = run_indoor("{ from_reference: true }", "lost_after: 2.0", out);
    ASSERT_TRUE(summary) << summary.status().message();
    EXPECT_LT(summary->ate_rmse, 0.05);
    EXPECT_EQ(summary->status_counts["lost"], 0u);
    std::filesystem::remove_all(out);
  }
}

std::vector<std::vector<double>> read_tum(const std::string& path) {
  std::vector<std::vector<double>> rows;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    std::istringstream fields(line);
    std::vector<double> row;
    for (double v; fields >> v;) row.push_back(v);
    if (row.size() == 8) rows.push_back(row);
  }
  return rows;
}

// The same kidnapped start with init.relocalize: once lost, bbs4d searches 3 m around the
// estimate (the mirror room across the hall is farther), the verified pose restarts the
// estimator, and tracking goes on from there.
TEST(Relocalization, AKidnappedStartIsFoundAgainAndTracked) {
  const std::string out = out_dir("relocalize");
  auto summary =
      run_indoor("{ " + kWrongStart + ", relocalize: true, relocalize_radius: 3.0, scan_span: 2.0, surface_distance: 0.03 }",
                 "lost_after: 1.0", out);
  ASSERT_TRUE(summary) << summary.status().message();
  EXPECT_EQ(summary->relocalizations, 1u);
  EXPECT_GE(summary->relocalization_attempts, summary->relocalizations);
  const auto estimate = read_tum(out + "/trajectory.tum"), reference = read_tum(out + "/reference.tum");
  ASSERT_GT(estimate.size(), 100u);
  ASSERT_GT(reference.size(), 100u);
  // The last 3 s against the reference at the same stamps.
  std::size_t compared = 0;
  double worst = 0.0;
  for (const auto& e : estimate) {
    if (e[0] < estimate.back()[0] - 3.0) continue;
    for (const auto& r : reference) {
      if (std::abs(r[0] - e[0]) > 1e-6) continue;
      worst = std::max(worst, std::hypot(e[1] - r[1], e[2] - r[2], e[3] - r[3]));
      ++compared;
    }
  }
  EXPECT_GT(compared, 25u);
  EXPECT_LT(worst, 0.1) << "tracked after the re-localization";
  std::filesystem::remove_all(out);
}

// Re-localization needs a global localizer, and lost detection to trigger it.
TEST(Relocalization, ConfigurationErrorsNameTheKey) {
  const std::string out = out_dir("bad");
  const std::string yaml = R"(
source: { module: sim, scenario: indoor_easy, duration: 1 }
registration: { module: vgicp, resolution: 0.25 }
estimator: { mode: tight }
init: { from_reference: true, relocalize: true }
)";
  const Config pipeline = Config::parse(yaml, "bad.yaml");
  ModuleHost host;
  RunOptions options;
  options.output_dir = out;
  auto summary = run_pipeline(pipeline, host, options);
  ASSERT_FALSE(summary);
  EXPECT_NE(summary.status().message().find("bad.yaml"), std::string::npos) << summary.status().message();
  EXPECT_NE(summary.status().message().find("init.relocalize needs a `global:` localizer"), std::string::npos)
      << summary.status().message();
  std::filesystem::remove_all(out);
}

// Re-localization is on by default where it can work, and odometry mode (no map factors, never
// lost) runs the same file without it instead of refusing it: `tether bench` runs every mode
// from one pipeline.
TEST(Relocalization, OnByDefaultAndIgnoredInOdometryMode) {
  const std::string out = out_dir("modes");
  const std::string yaml = R"(
source: { module: sim, scenario: indoor_easy, duration: 2 }
preprocess: [ { module: voxel_grid, leaf: 0.1 } ]
registration: { module: vgicp, resolution: 0.25 }
estimator: { mode: odometry }
global: { module: bbs4d, max_points: 500 }
init: { from_reference: true, relocalize: true }
)";
  auto summary = test::run_yaml(yaml, out);
  ASSERT_TRUE(summary) << summary.status().message();
  EXPECT_EQ(summary->relocalization_attempts, 0u);
  EXPECT_EQ(summary->status_counts["lost"], 0u);
  EXPECT_GT(summary->frames, 10u);
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace tether
