// The session's live semantics on hand-made streams, without an estimator (every frame is
// `initializing`, so what is tested is the session's own bookkeeping): a lidar that goes silent
// while the IMU runs on, an IMU pause, stamps that jump back, the old stream's tail after a jump.
#include <tether/engine/session.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace tether {
namespace {

constexpr double kImuRate = 200.0, kScanRate = 10.0;

Scan scan_at(double stamp) {
  Scan scan;
  scan.cloud = std::make_shared<PointCloud>();
  scan.cloud->stamp = stamp;
  scan.cloud->points.emplace_back(1.0f, 2.0f, 3.0f);
  return scan;
}

ImuSample imu_at(double stamp) {
  ImuSample imu;
  imu.stamp = stamp;
  imu.acc = Vector3(0.0, 0.0, 9.81);
  return imu;
}

// What came out of a session, frame by frame, with the status after each event.
struct Fed {
  std::vector<FrameOutput> frames;
  std::vector<double> no_scans;  ///< stamps of the no_scans reports
};

// IMU samples at 200 Hz and scans at 10 Hz over [from, to), a scan after the IMU sample of its
// stamp (as it arrives: after its sweep); `scan_wanted` drops scans, `imu_wanted` IMU samples.
template <typename ScanWanted, typename ImuWanted>
void feed(LocalizationSession& session, Fed& fed, double from, double to, ScanWanted scan_wanted, ImuWanted imu_wanted) {
  const auto take = [&](const std::vector<SessionFrame>& ready) {
    for (const SessionFrame& f : ready) {
      fed.frames.push_back(f.output);
      if (f.output.status == TrackingStatus::kNoScans) {
        fed.no_scans.push_back(f.output.stamp);
        EXPECT_EQ(f.output.cloud, nullptr);
        EXPECT_EQ(session.status().tracking, TrackingStatus::kNoScans);
      }
    }
  };
  const int imu_per_scan = static_cast<int>(kImuRate / kScanRate);
  for (int k = 0;; ++k) {
    const double t = from + k / kImuRate;
    if (t >= to - 1e-9) break;
    if (imu_wanted(t)) take(session.add_imu(imu_at(t)));
    if (k % imu_per_scan == 0 && scan_wanted(t)) take(session.add_scan(scan_at(t)));
  }
}

const auto kAll = [](double) { return true; };

LocalizationSession make_session(double scan_timeout = 1.0) {
  SessionSetup setup;
  setup.live.scan_timeout = scan_timeout;
  return LocalizationSession(std::move(setup));
}

TEST(LiveFaults, ASilentLidarIsReportedAtTheTimeoutAndEveryTimeoutWhileItLasts) {
  LocalizationSession session = make_session();
  Fed fed;
  // Scans up to 1.0 s, none in [1.05, 3.35), then again.
  feed(session, fed, 0.0, 5.0, [](double t) { return t < 1.05 || t > 3.35; }, kAll);
  // The last scan arrived at 1.0 s of IMU time: no_scans at 2.0 and 3.0, none before, none after 3.4.
  ASSERT_EQ(fed.no_scans.size(), 2u);
  EXPECT_NEAR(fed.no_scans[0], 2.0, 1.0 / kImuRate + 1e-9);
  EXPECT_NEAR(fed.no_scans[1], 3.0, 1.0 / kImuRate + 1e-9);
  EXPECT_EQ(session.stats().no_scans_reports, 2u);
  // The scans that came back are frames again, and the status is theirs.
  EXPECT_EQ(fed.frames.back().status, TrackingStatus::kInitializing);
  EXPECT_EQ(session.status().tracking, TrackingStatus::kInitializing);
  EXPECT_EQ(session.status().frames, 11u + 16u);  // 0.0..1.0 and 3.4..4.9
}

TEST(LiveFaults, ALidarThatNeverStartsIsReportedTooAndZeroTimeoutNever) {
  LocalizationSession session = make_session();
  Fed fed;
  feed(session, fed, 10.0, 12.5, [](double) { return false; }, kAll);
  ASSERT_EQ(fed.no_scans.size(), 2u);  // 1 s and 2 s after the first IMU sample
  EXPECT_NEAR(fed.no_scans[0], 11.0, 1e-9);
  LocalizationSession never = make_session(0.0);
  Fed none;
  feed(never, none, 10.0, 12.5, [](double) { return false; }, kAll);
  EXPECT_TRUE(none.frames.empty());
}

TEST(LiveFaults, APauseOfTheWholeStreamIsNotALidarSilence) {
  LocalizationSession session = make_session();
  Fed fed;
  // Scans and IMU both stop for 3 s (a blackout, a kidnapping): nothing was silent while the IMU ran.
  const auto outside = [](double t) { return t < 1.0 || t >= 4.0; };
  feed(session, fed, 0.0, 6.0, outside, outside);
  EXPECT_TRUE(fed.no_scans.empty());
  EXPECT_EQ(session.stats().resets, 0u);
}

TEST(LiveFaults, StampsJumpingBackResetTheSessionOnceAndItGoesOn) {
  LocalizationSession session = make_session();
  Fed fed;
  feed(session, fed, 100.0, 103.0, kAll, kAll);
  const std::size_t before = fed.frames.size();
  // A sample a little late (within backward_tolerance) is no jump.
  EXPECT_TRUE(session.add_imu(imu_at(102.95)).empty());
  EXPECT_EQ(session.stats().resets, 0u);
  // The bag loops: back to 100 s. The IMU sample that jumped resets the session.
  feed(session, fed, 100.0, 101.0, kAll, kAll);
  EXPECT_EQ(session.stats().resets, 1u);
  ASSERT_EQ(session.stats().reset_stamps.size(), 1u);
  EXPECT_DOUBLE_EQ(session.stats().reset_stamps[0], 100.0);
  EXPECT_EQ(session.status().resets, 1u);
  // The old stream's tail (its last scan, delivered after the jump) is dropped, not a second jump.
  EXPECT_TRUE(session.add_scan(scan_at(102.9)).empty());
  EXPECT_EQ(session.stats().stale_dropped, 1u);
  feed(session, fed, 101.0, 102.0, kAll, kAll);
  EXPECT_EQ(session.stats().resets, 1u);
  EXPECT_EQ(fed.frames.size(), before + 20u);  // every scan of the second pass became a frame
  EXPECT_TRUE(fed.no_scans.empty());
  // A scan that jumps back resets too.
  EXPECT_EQ(session.add_scan(scan_at(50.0)).size(), 1u);
  EXPECT_EQ(session.stats().resets, 2u);
  EXPECT_DOUBLE_EQ(session.stats().reset_stamps[1], 50.0);
}

TEST(LiveFaults, AShortJumpBackResetsAndTakesTheNewStreamAsItComes) {
  LocalizationSession session = make_session();
  Fed fed;
  feed(session, fed, 0.0, 2.0, kAll, kAll);
  // 0.3 s back: too short to tell the old stream's tail from the new one; nothing of it is dropped.
  feed(session, fed, 1.7, 3.0, kAll, kAll);
  EXPECT_EQ(session.stats().resets, 1u);
  EXPECT_EQ(session.stats().stale_dropped, 0u);
  EXPECT_EQ(fed.frames.size(), 20u + 13u);
}

}  // namespace
}  // namespace tether
