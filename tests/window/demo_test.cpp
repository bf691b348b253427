// The demo (`tether run` with no argument: config/demo.yaml, the fair indoor_hard) must show
// tether working: its first 60 s (quick motion through the hall, into the corridor) tracked, and
// every status true to the error (integrity against the ground truth).
#include <tether/engine/host.hpp>
#include <tether/engine/pipeline.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "pipeline_run.hpp"

namespace tether {
namespace {

// A shipped pipeline (config/NAME) with overrides, checked (every problem a failure) and run.
Result<RunSummary> run_config(const std::string& name, const std::vector<std::string>& sets, RunOptions options) {
  std::vector<Diagnostic> problems;
  auto pipeline = load_pipeline(std::string(TETHER_SOURCE_DIR) + "/config/" + name, sets, problems);
  for (const Diagnostic& d : problems) ADD_FAILURE() << d.to_string();
  if (!pipeline) return pipeline.status();
  ModuleHost host;
  for (const Diagnostic& d : check_pipeline(*pipeline, host)) ADD_FAILURE() << d.to_string();
  return run_pipeline(*pipeline, host, options);
}

TEST(Demo, TheFirstMinuteIsTrackedAndItsStatusesAreTrue) {
  RunOptions options;
  options.output_dir = test::temp_dir("demo", "first_minute");
  options.max_frames = 600;
  auto summary = run_config("demo.yaml", {}, options);
  ASSERT_TRUE(summary) << summary.status().message();
  ASSERT_TRUE(summary->evaluated);
  EXPECT_EQ(summary->frames, 600u);
  EXPECT_LT(summary->ate_rmse, 0.15);
  EXPECT_EQ(summary->corruptions, 0u);
  EXPECT_GT(summary->status_counts["tracking_on_map"], 400u);
  ASSERT_TRUE(summary->integrity_evaluated);
  EXPECT_EQ(summary->integrity.on_map_violations, 0u);
  EXPECT_EQ(summary->integrity.unflagged_frames, 0u);
  EXPECT_TRUE(std::filesystem::exists(summary->plot_path)) << summary->plot_path;
  std::filesystem::remove_all(options.output_dir);
}

// indoor_kidnap: the sensor is carried 10.6 m into another room during a 3 s blackout of scans
// and IMU (41.4-44.4 s). The first frame after it must be lost (the sensor may have gone
// anywhere), no status may claim the map while metres off, and no wrong place may be accepted
// although rooms here repeat (the true place leads its look-alikes by a few per cent at each
// attempt; when it is found again is measured by `tether bench`, it depends on the machine's load).
TEST(Kidnapping, LostAtTheFirstFrameAfterTheBlackoutAndNoWrongPlace) {
  RunOptions options;
  options.output_dir = test::temp_dir("demo", "kidnap");
  options.plot = false;
  auto summary = run_config("indoor_kidnap.yaml", {"source.duration=52"}, options);
  ASSERT_TRUE(summary) << summary.status().message();
  ASSERT_TRUE(summary->integrity_evaluated);
  EXPECT_GT(summary->status_counts["lost"], 50u);
  ASSERT_EQ(summary->integrity.excursions.size(), 1u);
  const IntegrityExcursion& x = summary->integrity.excursions.front();
  EXPECT_NEAR(x.start_s, 44.4, 0.15);
  EXPECT_LE(x.lost_s - x.start_s, 0.15) << "lost at the first frame after the blackout";
  EXPECT_EQ(summary->integrity.on_map_violations, 0u);
  EXPECT_EQ(summary->integrity.unflagged_frames, 0u);
  EXPECT_EQ(summary->wrong_relocalizations, 0u);
  std::filesystem::remove_all(options.output_dir);
}

}  // namespace
}  // namespace tether
