// The demo (`tether run` with no argument: config/demo.yaml, the fair indoor_hard) must show
// tether working: its first 60 s (quick motion through the hall, into the corridor) tracked, and
// every status true to the error (integrity against the ground truth).
#include <tether/host.hpp>
#include <tether/pipeline.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "pipeline_run.hpp"

namespace tether {
namespace {

TEST(Demo, TheFirstMinuteIsTrackedAndItsStatusesAreTrue) {
  std::vector<Diagnostic> problems;
  auto pipeline = load_pipeline(std::string(TETHER_SOURCE_DIR) + "/config/demo.yaml", {}, problems);
  ASSERT_TRUE(pipeline) << (problems.empty() ? std::string() : problems.front().to_string());
  ModuleHost host;
  for (const Diagnostic& d : check_pipeline(*pipeline, host)) ADD_FAILURE() << d.to_string();
  RunOptions options;
  options.output_dir = test::temp_dir("demo", "first_minute");
  options.progress = false;
  options.max_frames = 600;
  auto summary = run_pipeline(*pipeline, host, options);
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

}  // namespace
}  // namespace tether
