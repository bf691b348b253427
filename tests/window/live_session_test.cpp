// The session's live semantics on simulated data, with the estimator: the lidar silent for 2 s
// while the IMU runs on (no_scans at the timeout, tracking on the map again after), and the
// stream replayed from its start (stamps jump back: one reset, then tracking as on the first pass).
// The sensor rests for its first 5 s and then walks at 0.7 m/s: the faults come while it walks.
#include <tether/engine/session.hpp>
#include <tether/engine/host.hpp>
#include <tether/engine/pipeline.hpp>

#include "pipeline_run.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <limits>

namespace tether {
namespace {

// A piece of indoor_easy that starts from its reference; the solver's time budget lifted so that
// the result does not depend on the machine's load.
constexpr const char* kPipeline = R"(
source: { module: sim, scenario: indoor_easy, duration: 10 }
preprocess:
  - { module: crop, min_range: 0.3, max_range: 6.0 }
  - { module: voxel_grid, leaf: 0.1 }
registration: { module: vgicp, resolution: 0.3 }
estimator: { mode: tight, window: 3.0, max_solver_time: 10.0 }
init: { from_reference: true, relocalize: false }
live: { scan_timeout: 1.0 }
)";

// The simulated stream as a list, to be pushed (in parts, again) by the tests.
struct Recorded {
  std::vector<Event> events;
  std::vector<ReferencePose> reference;
};

class LiveSession : public ::testing::Test {
 protected:
  void SetUp() override {
    pipeline_ = Config::parse(kPipeline, std::string(TETHER_SOURCE_DIR) + "/config/test_pipeline.yaml");
    for (const auto& problem : check_pipeline(pipeline_, host_)) ADD_FAILURE() << problem.to_string();
    context_.base_dir = pipeline_.base_dir();
    context_.output_dir = test::temp_dir("live", "session");
    context_.num_threads = 2;
    auto info = host_.find(ModuleKind::kSource, "sim");
    ASSERT_TRUE(info.is_ok());
    auto source = host_.create<Source>("sim");
    ASSERT_TRUE(source.is_ok());
    ASSERT_TRUE((*source)->configure(with_defaults(pipeline_["source"], info->params), context_).is_ok());
    source_info_ = (*source)->info();
    Event event;
    while ((*source)->next(event).is_ok()) {
      if (auto* ref = std::get_if<ReferencePose>(&event)) recorded_.reference.push_back(*ref);
      recorded_.events.push_back(event);
    }
    auto setup = make_session_setup(pipeline_, host_, context_, source_info_);
    ASSERT_TRUE(setup.is_ok()) << setup.status().message();
    session_ = std::make_unique<LocalizationSession>(std::move(*setup));
  }

  // Pushes the recorded events whose stamps are in [from, to) and that `keep` keeps (each scan a
  // copy: the session works on its cloud in place); collects the frames.
  void push(double from, double to, const std::function<bool(const Event&)>& keep = {}) {
    for (const Event& event : recorded_.events) {
      const double t = stamp_of(event);
      if (t < from || t >= to || (keep && !keep(event))) continue;
      std::vector<SessionFrame> ready;
      if (auto* imu = std::get_if<ImuSample>(&event)) ready = session_->add_imu(*imu);
      if (auto* ref = std::get_if<ReferencePose>(&event)) ready = session_->add_reference(*ref);
      if (auto* scan = std::get_if<Scan>(&event)) {
        Scan copy = *scan;
        copy.cloud = std::make_shared<PointCloud>(*scan->cloud);
        ready = session_->add_scan(std::move(copy));
      }
      for (const SessionFrame& f : ready) frames_.push_back(f.output);
    }
  }

  // [m] the frame's position error against the nearest reference pose (none within 20 ms: infinity).
  double error(const FrameOutput& f) const {
    const auto near = std::min_element(recorded_.reference.begin(), recorded_.reference.end(),
                                       [&](const ReferencePose& a, const ReferencePose& b) {
                                         return std::abs(a.stamp - f.stamp) < std::abs(b.stamp - f.stamp);
                                       });
    if (near == recorded_.reference.end() || std::abs(near->stamp - f.stamp) > 0.02) return std::numeric_limits<double>::infinity();
    return (near->T_world_imu.translation() - f.T_world_imu.translation()).norm();
  }

  Config pipeline_;
  ModuleHost host_;
  ModuleContext context_;
  SourceInfo source_info_;
  Recorded recorded_;
  std::unique_ptr<LocalizationSession> session_;
  std::vector<FrameOutput> frames_;
};

TEST_F(LiveSession, ScansStoppingFor2sRaiseNoScansAtTheTimeoutAndTrackingComesBack) {
  // Scans in [6.5, 8.5) s never arrive; the IMU (and the reference) go on.
  constexpr double kFrom = 6.5, kTo = 8.5;
  push(0.0, 100.0, [](const Event& e) {
    const auto* scan = std::get_if<Scan>(&e);
    return !(scan && scan->cloud->stamp >= kFrom && scan->cloud->stamp < kTo);
  });
  double last_before = -1.0, first_after = -1.0;
  std::vector<double> reports;
  for (const FrameOutput& f : frames_) {
    if (f.status == TrackingStatus::kNoScans) {
      reports.push_back(f.stamp);
    } else if (f.stamp < kFrom) {
      last_before = f.stamp;
    } else if (first_after < 0.0) {
      first_after = f.stamp;
    }
  }
  ASSERT_GT(last_before, kFrom - 0.5);
  ASSERT_GE(first_after, kTo);
  // The first report within the timeout of the last scan's arrival (its stamp, plus a sweep of
  // IMU time at most), one a second after, none once scans are back.
  ASSERT_GE(reports.size(), 1u);
  EXPECT_GE(reports.front() - last_before, 1.0);
  EXPECT_LE(reports.front() - last_before, 1.0 + 0.1 + 0.011);
  for (std::size_t k = 1; k < reports.size(); ++k) EXPECT_NEAR(reports[k] - reports[k - 1], 1.0, 0.006);
  EXPECT_GT(reports.back(), first_after - 1.0 - 0.011);  // none missing at the end...
  EXPECT_LE(reports.back(), first_after + 0.11);         // ...and none once the scans are back
  EXPECT_EQ(session_->stats().no_scans_reports, reports.size());
  // Tracking comes back: on the map within a second of the scans' return, and to the end.
  std::size_t on_map_after = 0, after = 0;
  double first_on_map = -1.0, worst_after = 0.0;
  for (const FrameOutput& f : frames_) {
    if (f.status == TrackingStatus::kNoScans || f.stamp < kTo) continue;
    ++after;
    worst_after = std::max(worst_after, error(f));
    if (f.status != TrackingStatus::kTrackingOnMap) continue;
    ++on_map_after;
    if (first_on_map < 0.0) first_on_map = f.stamp;
  }
  EXPECT_GE(first_on_map, kTo);
  EXPECT_LT(first_on_map, kTo + 1.0);
  EXPECT_GE(on_map_after, after - 10) << "of " << after << " frames after the gap";
  EXPECT_LT(worst_after, 0.15);
  EXPECT_EQ(session_->status().tracking, TrackingStatus::kTrackingOnMap);
  EXPECT_EQ(session_->stats().resets, 0u);
}

TEST_F(LiveSession, TheStreamReplayedFromItsStartResetsOnceAndTracksAgain) {
  push(0.0, 100.0);
  const std::size_t first_pass = frames_.size();
  ASSERT_GT(first_pass, 30u);
  EXPECT_EQ(frames_.back().status, TrackingStatus::kTrackingOnMap);
  // The bag loops: its start again, stamps 10 s and 2.7 m back. No exception, one reset, and the
  // second pass starts over from its reference as the first did.
  push(0.0, 100.0);
  EXPECT_EQ(session_->stats().resets, 1u);
  ASSERT_EQ(session_->stats().reset_stamps.size(), 1u);
  EXPECT_LT(session_->stats().reset_stamps[0], 0.1);
  ASSERT_GT(frames_.size(), first_pass + 60u);
  EXPECT_LT(frames_[first_pass].stamp, 0.5);  // the next frame is the second pass's first
  // Never a silent wrong pose: every frame after the reset that has a pose is near the truth;
  // and it tracks on the map to the end.
  std::size_t on_map = 0;
  for (std::size_t k = first_pass; k < frames_.size(); ++k) {
    const FrameOutput& f = frames_[k];
    EXPECT_NE(f.status, TrackingStatus::kNoScans) << f.stamp;
    if (f.status == TrackingStatus::kInitializing) continue;
    EXPECT_LT(error(f), 0.15) << "at " << f.stamp << " s after the reset, " << to_string(f.status);
    on_map += f.status == TrackingStatus::kTrackingOnMap;
  }
  EXPECT_GE(on_map, frames_.size() - first_pass - 10);
  EXPECT_EQ(session_->status().tracking, TrackingStatus::kTrackingOnMap);
}

}  // namespace
}  // namespace tether
