// LiveEventQueue: the rules the live sources (source/ros1, source/ros2) hand events on by, with
// the callbacks played from this thread.
#include <tether/live_queue.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace tether {
namespace {

PointCloudPtr scan_at(double stamp) {
  auto cloud = std::make_shared<PointCloud>();
  cloud->stamp = stamp;
  cloud->points.push_back(Eigen::Vector3f(1.0f, 0.0f, 0.0f));
  return cloud;
}

ImuSample imu_at(double stamp, double acc_z = 9.81) {
  ImuSample s;
  s.stamp = stamp;
  s.acc = Vector3(0.0, 0.0, acc_z);
  s.gyro = Vector3::Zero();
  return s;
}

/// What the queue hands on until it has nothing ready: 'i' for an IMU sample, 's' for a scan, 'a'
/// for an aux event (the stop flag set, so that next() flushes and ends rather than waits).
std::string drain(LiveEventQueue& queue, std::atomic<bool>& stop, std::vector<double>* stamps = nullptr) {
  stop = true;
  std::string kinds;
  Event event;
  while (queue.next(event)) {
    kinds += std::holds_alternative<ImuSample>(event) ? 'i' : std::holds_alternative<Scan>(event) ? 's' : 'a';
    if (stamps) stamps->push_back(stamp_of(event));
  }
  return kinds;
}

struct Fixture {
  LiveTopicSettings settings;
  std::atomic<bool> stop{false};
  LiveQueueOptions options() {
    LiveQueueOptions o;
    o.description = "test";
    o.stop = &stop;
    return o;
  }
};

TEST(LiveEventQueue, EventsLeaveInStampOrderOnceTheOtherStreamCaughtUp) {
  Fixture f;
  f.settings.acc_unit = "m/s2";
  LiveEventQueue queue(f.settings, f.options());
  queue.add_imu(imu_at(0.00), "imu");
  queue.add_imu(imu_at(0.01), "imu");
  queue.add_scan(scan_at(0.005), "lidar");  // published after the IMU sample stamped later
  queue.add_imu(imu_at(0.02), "imu");
  std::vector<double> stamps;
  EXPECT_EQ(drain(queue, f.stop, &stamps), "isii");
  EXPECT_EQ(stamps, (std::vector<double>{0.00, 0.005, 0.01, 0.02}));
}

TEST(LiveEventQueue, NothingLeavesWhileTheAccelerometerUnitIsLearntThenGIsScaled) {
  Fixture f;  // acc_unit auto
  LiveEventQueue queue(f.settings, f.options());
  for (std::size_t i = 0; i + 1 < kLiveUnitSamples; ++i) queue.add_imu(imu_at(0.01 * i, 1.0), "imu");
  queue.add_scan(scan_at(0.05), "lidar");
  std::atomic<bool> got{false};
  Event event;
  std::thread consumer([&] { got = static_cast<bool>(queue.next(event)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_FALSE(got.load()) << "an event left before the unit was known";
  queue.add_imu(imu_at(0.01 * (kLiveUnitSamples - 1), 1.0), "imu");  // the last sample decides: g
  consumer.join();
  ASSERT_TRUE(got.load());
  ASSERT_TRUE(std::holds_alternative<ImuSample>(event));
  EXPECT_NEAR(std::get<ImuSample>(event).acc.z(), kStandardGravity, 1e-9);
}

TEST(LiveEventQueue, TheOldestWaitingScanIsDroppedWhenBehindNeverAnImuSample) {
  Fixture f;
  f.settings.imu_topic = "none";
  f.settings.max_pending_scans = 2;
  LiveEventQueue queue(f.settings, f.options());
  for (int i = 0; i < 5; ++i) queue.add_scan(scan_at(0.25 * i), "lidar");
  std::vector<double> stamps;
  EXPECT_EQ(drain(queue, f.stop, &stamps), "ss");
  EXPECT_EQ(stamps, (std::vector<double>{0.75, 1.0}));
}

TEST(LiveEventQueue, ALateMessageIsDroppedAJumpBackStartsTheStreamOver) {
  Fixture f;
  f.settings.imu_topic = "none";
  f.settings.jump_back = 1.0;
  LiveEventQueue queue(f.settings, f.options());
  Event event;
  queue.add_scan(scan_at(10.0), "lidar");
  ASSERT_TRUE(queue.next(event));         // handed on: 10.0
  queue.add_scan(scan_at(9.8), "lidar");  // 0.2 s late: dropped
  queue.add_scan(scan_at(2.0), "lidar");  // 8 s back: a new stream
  queue.add_scan(scan_at(2.1), "lidar");
  std::vector<double> stamps;
  EXPECT_EQ(drain(queue, f.stop, &stamps), "ss");
  EXPECT_EQ(stamps, (std::vector<double>{2.0, 2.1}));
}

TEST(LiveEventQueue, AnOperatorsPoseGoesOutFirstInTheImuFrameStampedInOrder) {
  Fixture f;
  f.settings.imu_topic = "none";
  LiveQueueOptions o = f.options();
  o.T_imu_base.translation() = Vector3(0.0, 0.0, 0.5);  // the base 0.5 m above the IMU
  LiveEventQueue queue(f.settings, o);
  Event event;
  queue.add_scan(scan_at(3.0), "lidar");
  ASSERT_TRUE(queue.next(event));
  queue.add_scan(scan_at(3.1), "lidar");
  Isometry3 T_world_base = Isometry3::Identity();
  T_world_base.translation() = Vector3(4.0, 5.0, 1.0);
  queue.add_operator_pose(T_world_base, Matrix6::Identity());
  queue.add_relocalize_request("/tether/relocalize");
  ASSERT_TRUE(queue.next(event));
  ASSERT_TRUE(std::holds_alternative<AuxMeasurement>(event));
  const AuxMeasurement& pose = std::get<AuxMeasurement>(event);
  EXPECT_EQ(pose.kind, "initial_pose");
  EXPECT_DOUBLE_EQ(pose.stamp, 3.0);
  ASSERT_EQ(pose.value.size(), 7);
  EXPECT_NEAR(pose.value[2], 0.5, 1e-12);  // the IMU 0.5 m below the base
  EXPECT_EQ(drain(queue, f.stop), "as");
}

TEST(LiveEventQueue, TheExtrinsicComesFromStaticTransformsBetweenTheFirstFrames) {
  Fixture f;
  f.settings.extrinsic_wait = 5.0;
  LiveEventQueue queue(f.settings, f.options());
  std::thread driver([&] {
    queue.add_imu(imu_at(0.0), "imu_link");
    queue.add_scan(scan_at(0.0), "os_lidar");
    Isometry3 T_base_imu = Isometry3::Identity(), T_base_lidar = Isometry3::Identity();
    T_base_imu.translation() = Vector3(0.1, 0.0, 0.0);
    T_base_lidar.translation() = Vector3(0.1, 0.0, 0.3);
    queue.add_static_transform("base_link", "imu_link", T_base_imu);
    queue.add_static_transform("base_link", "os_lidar", T_base_lidar);
  });
  const std::optional<Isometry3> T = queue.wait_for_extrinsic();
  driver.join();
  ASSERT_TRUE(T.has_value());
  EXPECT_TRUE(T->translation().isApprox(Vector3(0.0, 0.0, 0.3), 1e-12));
}

TEST(LiveEventQueue, TheStreamEndsAfterEndAfterIdleWithWhatWaitedFlushed) {
  Fixture f;
  f.settings.imu_topic = "none";
  f.settings.end_after_idle = 0.2;
  LiveEventQueue queue(f.settings, f.options());
  queue.add_scan(scan_at(1.0), "lidar");
  Event event;
  ASSERT_TRUE(queue.next(event));
  const Status end = queue.next(event);  // no stop: only the idle time ends it
  EXPECT_EQ(end.code(), Status::Code::kEndOfStream);
}

TEST(LiveEventQueue, ACloudPublishedAfterItsSweepGoesOnAfterTheSweepsImu) {
  // A driver stamps the cloud at its sweep's start and publishes it at the end: the IMU samples of
  // the sweep have gone on (the reorder window passed) when it arrives. It is not late.
  Fixture f;
  f.settings.acc_unit = "m/s2";
  f.settings.reorder_window = 0.05;
  LiveEventQueue queue(f.settings, f.options());
  Event event;
  for (int k = 0; k <= 8; ++k) queue.add_imu(imu_at(1.0 + 0.01 * k), "imu");
  std::string kinds;
  std::vector<double> stamps;
  for (int k = 0; k < 3; ++k) {  // 1.00 .. 1.02: more than reorder_window before the newest sample
    ASSERT_TRUE(queue.next(event));
    kinds += std::holds_alternative<ImuSample>(event) ? 'i' : 's';
  }
  queue.add_scan(scan_at(1.01), "lidar");  // its sweep 1.01 .. 1.08; behind the IMU handed on
  ASSERT_TRUE(queue.next(event));
  ASSERT_TRUE(std::holds_alternative<Scan>(event)) << "the cloud goes on, not dropped as late";
  EXPECT_EQ(stamp_of(event), 1.01);
  queue.add_scan(scan_at(1.005), "lidar");  // behind the scan its own topic handed on: late
  kinds += 's' + drain(queue, f.stop, &stamps);
  EXPECT_EQ(kinds, "iiisiiiiii");
  EXPECT_EQ(stamps, (std::vector<double>{1.03, 1.04, 1.05, 1.06, 1.07, 1.08}));
}

TEST(LiveEventQueue, AScanCarriesItsReceiptAndTheDropsBeforeIt) {
  Fixture f;
  f.settings.imu_topic = "none";
  f.settings.max_pending_scans = 2;
  LiveEventQueue queue(f.settings, f.options());
  const auto before = std::chrono::steady_clock::now();
  for (int i = 0; i < 5; ++i) queue.add_scan(scan_at(0.1 * i), "lidar");  // 3 dropped: the estimator is behind
  const auto after = std::chrono::steady_clock::now();
  f.stop = true;
  std::vector<std::uint32_t> dropped;
  Event event;
  while (queue.next(event)) {
    const Scan& scan = std::get<Scan>(event);
    EXPECT_GE(scan.received, before);
    EXPECT_LE(scan.received, after);
    dropped.push_back(scan.dropped_before);
  }
  EXPECT_EQ(dropped, (std::vector<std::uint32_t>{3, 0}));
}

/// Plays `scans` scans 10 ms apart, each with 2 IMU samples, stamped by a lidar clock `lidar_ahead`
/// seconds ahead of the IMU's (whose clock is this process's steady clock).
void play_with_clocks(LiveEventQueue& queue, double lidar_ahead, std::size_t scans) {
  const auto now = [] { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); };
  for (std::size_t i = 0; i < scans; ++i) {
    queue.add_imu(imu_at(now()), "imu");
    queue.add_scan(scan_at(now() + lidar_ahead), "lidar");
    queue.add_imu(imu_at(now()), "imu");
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

TEST(LiveEventQueue, ClocksThatAgreeAreMeasuredAsSuch) {
  Fixture f;
  f.settings.acc_unit = "m/s2";
  LiveEventQueue queue(f.settings, f.options());
  play_with_clocks(queue, 0.0, kClockScans - 1);
  EXPECT_FALSE(queue.clock_offset()) << "decided before kClockScans scans";
  play_with_clocks(queue, 0.0, 1);
  ASSERT_TRUE(queue.clock_offset());
  EXPECT_NEAR(*queue.clock_offset(), 0.0, 0.005);
}

TEST(LiveEventQueue, ALidarClockAheadIsDetectedAndTheSettingCorrectsIt) {
  Fixture f;
  f.settings.acc_unit = "m/s2";
  f.settings.max_pending_scans = 100;  // nothing consumes while the scans come: keep them all
  {
    LiveEventQueue queue(f.settings, f.options());
    play_with_clocks(queue, 0.8, kClockScans);
    ASSERT_TRUE(queue.clock_offset());
    EXPECT_NEAR(*queue.clock_offset(), 0.8, 0.005);
  }
  // The correction the warning names: lidar_time_offset -0.8. The clouds go out 0.8 s earlier.
  f.settings.lidar_time_offset = -0.8;
  LiveEventQueue queue(f.settings, f.options());
  const double t0 = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  play_with_clocks(queue, 0.8, kClockScans);
  ASSERT_TRUE(queue.clock_offset());
  EXPECT_NEAR(*queue.clock_offset(), 0.0, 0.005);
  f.stop = true;
  Event event;
  while (queue.next(event)) {
    if (const Scan* scan = std::get_if<Scan>(&event)) {
      EXPECT_NEAR(scan->cloud->stamp, t0, 0.005) << "the first scan, stamped on the IMU's clock";
      break;
    }
  }
}

}  // namespace
}  // namespace tether
