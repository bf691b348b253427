// The engine's entry point driven by hand, as a live front end would: events pushed one by one,
// frames taken as they become ready.
#include <tether/engine/session.hpp>
#include <tether/engine/eval.hpp>
#include <tether/engine/host.hpp>
#include <tether/engine/pipeline.hpp>

#include "pipeline_run.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <functional>

namespace tether {
namespace {

// A short piece of indoor_easy that starts from its reference (the wait for it is the session's).
// The solver's time budget is lifted so that the result does not depend on the machine's load.
constexpr const char* kPipeline = R"(
source: { module: sim, scenario: indoor_easy, duration: 8 }
preprocess:
  - { module: crop, min_range: 0.3, max_range: 6.0 }
  - { module: voxel_grid, leaf: 0.1 }
registration: { module: vgicp, resolution: 0.3 }
estimator: { mode: tight, window: 3.0, max_solver_time: 10.0 }
global: { module: bbs4d }
)";

struct Pushed {
  std::vector<FrameOutput> frames;
  std::vector<ReferencePose> reference;
  SessionStats stats;
};

// Feeds the whole source to a session; `at_frame` is called after each frame.
Pushed push_all(const Config& pipeline, const ModuleHost& host, const std::string& out,
                const std::function<void(LocalizationSession&, const FrameOutput&)>& at_frame = {}) {
  Pushed pushed;
  ModuleContext context;
  context.base_dir = pipeline.base_dir();
  context.output_dir = out;
  context.num_threads = 2;
  auto info = host.find(ModuleKind::kSource, "sim");
  EXPECT_TRUE(info.is_ok());
  auto source = host.create<Source>("sim");
  EXPECT_TRUE(source.is_ok());
  if (!info || !source) return pushed;
  EXPECT_TRUE((*source)->configure(with_defaults(pipeline["source"], info->params), context).is_ok());
  auto setup = make_session_setup(pipeline, host, context, (*source)->info());
  EXPECT_TRUE(setup.is_ok()) << setup.status().message();
  if (!setup) return pushed;
  LocalizationSession session(std::move(*setup));
  const auto take = [&](const std::vector<SessionFrame>& ready) {
    for (const SessionFrame& f : ready) {
      pushed.frames.push_back(f.output);
      if (at_frame) at_frame(session, f.output);
    }
  };
  Event event;
  while ((*source)->next(event).is_ok()) {
    if (auto* imu = std::get_if<ImuSample>(&event)) take(session.add_imu(*imu));
    if (auto* ref = std::get_if<ReferencePose>(&event)) {
      pushed.reference.push_back(*ref);
      take(session.add_reference(*ref));
    }
    if (auto* scan = std::get_if<Scan>(&event)) take(session.add_scan(std::move(*scan)));
  }
  take(session.finish());
  pushed.stats = session.stats();
  EXPECT_EQ(session.status().scans_waiting, 0u);
  EXPECT_EQ(session.status().frames, pushed.frames.size());
  return pushed;
}

double ate(const Pushed& pushed) {
  std::vector<ReferencePose> estimate;
  for (const FrameOutput& f : pushed.frames) {
    if (f.status != TrackingStatus::kInitializing) estimate.push_back(ReferencePose{f.stamp, f.T_world_imu});
  }
  EvalSettings eval;
  eval.compute_rpe = false;
  eval.association.max_diff_s = 0.02;
  auto report = evaluate_trajectories(pushed.reference, estimate, eval);
  EXPECT_TRUE(report.is_ok()) << report.status().message();
  return report ? report->ape.translation.rmse : -1.0;
}

TEST(LocalizationSession, APushedStreamGivesTheRunsTrajectory) {
  const Config pipeline = Config::parse(std::string(kPipeline) + "init: { from_reference: true, relocalize: false }\n",
                                        std::string(TETHER_SOURCE_DIR) + "/config/test_pipeline.yaml");
  ModuleHost host;
  for (const auto& problem : check_pipeline(pipeline, host)) ADD_FAILURE() << problem.to_string();
  const std::string out = test::temp_dir("session", "run");
  RunOptions options;
  options.output_dir = out;
  auto run = run_pipeline(pipeline, host, options);
  ASSERT_TRUE(run.is_ok()) << run.status().message();
  const Pushed pushed = push_all(pipeline, host, test::temp_dir("session", "pushed"));
  // Frames come out in order, once each, and the estimate is the run's to the last digit.
  ASSERT_EQ(pushed.frames.size(), run->frames);
  for (std::size_t k = 1; k < pushed.frames.size(); ++k) EXPECT_GT(pushed.frames[k].stamp, pushed.frames[k - 1].stamp);
  // Every frame carries its preprocessed scan, the points it was estimated with.
  for (const FrameOutput& f : pushed.frames) {
    ASSERT_NE(f.cloud, nullptr) << "frame " << f.index;
    EXPECT_EQ(f.cloud->size(), f.num_points) << "frame " << f.index;
  }
  EXPECT_EQ(pushed.stats.frames, run->frames);
  EXPECT_EQ(pushed.stats.imu_samples, run->imu_samples);
  EXPECT_DOUBLE_EQ(ate(pushed), run->ate_rmse);
  EXPECT_LT(run->ate_rmse, 0.1);
  std::filesystem::remove_all(out);
  std::filesystem::remove_all(test::temp_dir("session", "pushed"));
}

TEST(LocalizationSession, ARequestedRelocalizationSearchesAtOnceAndNeverTakesAWrongPlace) {
  // An operator's "you are here" while tracking is fine: the session searches around the hint at
  // the next frame (a place it verifies twice would restart the estimator there; here the rooms
  // around the hint are alike enough that it refuses, which is the other right answer).
  const Config pipeline = Config::parse(std::string(kPipeline) + "init: { from_reference: true, relocalize: true }\n",
                                        std::string(TETHER_SOURCE_DIR) + "/config/test_pipeline.yaml");
  ModuleHost host;
  for (const auto& problem : check_pipeline(pipeline, host)) ADD_FAILURE() << problem.to_string();
  std::size_t asked_at = 0;
  const Pushed pushed =
      push_all(pipeline, host, test::temp_dir("session", "asked"), [&](LocalizationSession& session, const FrameOutput& frame) {
        if (frame.index != 40) return;
        GlobalSearchHint hint;
        hint.has_position = true;
        hint.position = Vector3(frame.T_world_imu.translation().x(), frame.T_world_imu.translation().y(), 0.0);
        hint.radius = 3.0;
        EXPECT_TRUE(session.request_relocalization(hint).is_ok());
        asked_at = session.stats().relocalization_attempts;
      });
  EXPECT_EQ(asked_at, 0u);  // tracking well: nothing searched before the request
  EXPECT_GE(pushed.stats.relocalization_attempts, 1u);
  for (const SessionStats::Relocalization& r : pushed.stats.relocalizations) {
    const auto near =
        std::min_element(pushed.reference.begin(), pushed.reference.end(), [&](const ReferencePose& a, const ReferencePose& b) {
          return std::abs(a.stamp - r.stamp) < std::abs(b.stamp - r.stamp);
        });
    EXPECT_LT((near->T_world_imu.translation() - r.T_world_imu.translation()).norm(), 0.3) << "at " << r.stamp << " s";
  }
  EXPECT_LT(ate(pushed), 0.1);
  std::filesystem::remove_all(test::temp_dir("session", "asked"));
}

TEST(LocalizationSession, ARelocalizationRequestWithoutALocalizerIsAnError) {
  SessionSetup setup;  // no estimator at all: scans are only preprocessed
  LocalizationSession session(std::move(setup));
  const Status status = session.request_relocalization();
  EXPECT_FALSE(status.is_ok());
  EXPECT_NE(status.message().find("global"), std::string::npos) << status.message();
  Scan scan;
  scan.cloud = std::make_shared<PointCloud>();
  scan.cloud->stamp = 1.0;
  scan.cloud->points.emplace_back(1.0f, 2.0f, 3.0f);
  const std::vector<SessionFrame> ready = session.add_scan(scan);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready.front().output.status, TrackingStatus::kInitializing);
  EXPECT_EQ(session.status().tracking, TrackingStatus::kInitializing);
}

}  // namespace
}  // namespace tether
