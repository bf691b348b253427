#include <tether/live_queue.hpp>
#include <tether/log.hpp>

#include <algorithm>
#include <cmath>
#include <utility>

namespace tether {

namespace {
constexpr std::chrono::milliseconds kPoll(50);

double seconds_of(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(t.time_since_epoch()).count();
}

double median_of(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}
}  // namespace

LiveEventQueue::LiveEventQueue(const LiveTopicSettings& settings, LiveQueueOptions options)
    : s_(settings), o_(std::move(options)) {
  acc_scale_ = s_.acc_unit == "g" ? kStandardGravity : 1.0;
}

// A message came: the stream is not idle, and the first of a kind names its frame.
void LiveEventQueue::touch(const std::string& frame_id, std::string& frame) {
  last_message_ = Clock::now();
  have_data_ = true;
  if (frame.empty()) frame = frame_id;
}

bool LiveEventQueue::stopping() const { return (o_.stop != nullptr && o_.stop->load()) || (o_.alive && !o_.alive()); }

void LiveEventQueue::add_cloud(const PackedCloud& packed, const std::string& frame_id) {
  const Clock::time_point received = Clock::now();  // the frame's latency counts the decoding
  PointTimeOptions time;
  time.field = s_.point_time;
  time.stamp_at = s_.stamp_at;
  auto cloud = std::make_shared<PointCloud>();
  std::size_t dropped_points = 0;
  const Status s = decode_packed_cloud(packed, time, s_.points_topic, *cloud, dropped_points);
  if (s) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      dropped_points_ += dropped_points;
    }
    queue_scan(std::move(cloud), frame_id, received);
    return;
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  touch(frame_id, lidar_frame_);
  ++received_scans_;
  if (bad_clouds_++ == 0) spdlog::warn("{} (dropped, as any more: counted)", s.message());
}

void LiveEventQueue::add_scan(PointCloudPtr cloud, const std::string& frame_id) {
  queue_scan(std::move(cloud), frame_id, Clock::now());
}

void LiveEventQueue::queue_scan(PointCloudPtr cloud, const std::string& frame_id, Clock::time_point received) {
  cloud->stamp += s_.lidar_time_offset;
  const std::lock_guard<std::mutex> lock(mutex_);
  touch(frame_id, lidar_frame_);
  ++received_scans_;
  const double stamp = cloud->stamp;
  if (!clock_offset_ && s_.has_imu() && std::isfinite(stamp)) {
    // The sweep's end is what arrives last: compare that with the arrival.
    float last = 0.0f;
    for (float t : cloud->times) last = std::isfinite(t) ? std::max(last, t) : last;
    lidar_lead_.push_back(stamp + static_cast<double>(last) - seconds_of(received));
    compare_clocks();
  }
  if (too_late(stamp, emitted_scan_)) return;
  // While the accelerometer's unit is being learnt (the first samples), nothing is handed on: the
  // scans of that second wait, and are not "behind".
  const bool learning = s_.has_imu() && s_.acc_unit == "auto" && !acc_decided_;
  if (!learning && scans_.size() >= static_cast<std::size_t>(s_.max_pending_scans)) {
    if (dropped_scans_++ == 0)
      spdlog::warn("{}: the estimator is behind: the oldest waiting scan dropped (and any more, counted)", s_.points_topic);
    scans_.pop_front();
    ++drops_since_handed_;
  }
  Scan scan;
  scan.cloud = std::move(cloud);
  scan.received = received;
  scans_.push_back(std::move(scan));
  latest_ = std::max(latest_, stamp);
  ready_.notify_one();
}

void LiveEventQueue::add_imu(const ImuSample& sample, const std::string& frame_id) {
  const std::lock_guard<std::mutex> lock(mutex_);
  touch(frame_id, imu_frame_);
  ++received_imu_;
  if (!sample.acc.allFinite() || !sample.gyro.allFinite()) {
    if (bad_imu_++ == 0) spdlog::warn("{}: non-finite IMU sample dropped (and any more, counted)", s_.imu_topic);
    return;
  }
  if (!clock_offset_ && imu_lead_.size() < 100000) imu_lead_.push_back(sample.stamp - seconds_of(Clock::now()));
  if (too_late(sample.stamp, emitted_imu_)) return;
  if (s_.acc_unit == "auto" && !acc_decided_) {  // the unit is decided before the first sample is handed on
    norms_.push_back(sample.acc.norm());
    if (norms_.size() >= kLiveUnitSamples) decide_acc_unit();
  }
  imu_.push_back(sample);
  latest_ = std::max(latest_, sample.stamp);
  ready_.notify_one();
}

void LiveEventQueue::add_static_transform(const std::string& parent, const std::string& child, const Isometry3& T) {
  if (!T.matrix().allFinite()) return;
  const std::lock_guard<std::mutex> lock(mutex_);
  tf_.add(parent, child, T);
  ready_.notify_one();
}

// An operator's pose goes out as the next event, whatever its stamp says (RViz stamps it with its
// own clock, which need not be the sensors').
void LiveEventQueue::add_operator_pose(const Isometry3& T_world_base, const Matrix6& covariance) {
  const Isometry3 T = T_world_base * o_.T_imu_base.inverse();
  const Eigen::Quaterniond q(T.linear());
  AuxMeasurement pose;
  pose.kind = "initial_pose";  // the session's own kind: tether/engine/session.hpp, kInitialPoseKind
  pose.value.resize(7);
  pose.value << T.translation(), q.x(), q.y(), q.z(), q.w();
  pose.covariance = covariance;
  const std::lock_guard<std::mutex> lock(mutex_);
  operator_events_.push_back(std::move(pose));
  spdlog::info("{}: an operator's pose on {}: x {:.2f} y {:.2f}", o_.description, s_.initial_pose_topic, T.translation().x(),
               T.translation().y());
  ready_.notify_one();
}

// The request is only handed on: whether the session can re-localize, it says in its log.
void LiveEventQueue::add_relocalize_request(const std::string& via) {
  AuxMeasurement ask;
  ask.kind = "relocalize";  // the session's own kind: tether/engine/session.hpp, kRelocalizeKind
  const std::lock_guard<std::mutex> lock(mutex_);
  operator_events_.push_back(std::move(ask));
  spdlog::info("{}: re-localization asked on {}", o_.description, via);
  ready_.notify_one();
}

Status LiveEventQueue::next(Event& event) {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    if (pop_ready(event, /*flush=*/false)) return Status::ok();
    const bool stop = stopping();
    const bool idle =
        s_.end_after_idle > 0.0 && have_data_ && Clock::now() - last_message_ > std::chrono::duration<double>(s_.end_after_idle);
    if (stop || idle) {
      if (pop_ready(event, /*flush=*/true)) return Status::ok();
      report_end(stop ? "the run was stopped" : "no message for end_after_idle");
      return Status::error(Status::Code::kEndOfStream, "end of the live stream");
    }
    ready_.wait_for(lock, kPoll);
  }
}

std::optional<Isometry3> LiveEventQueue::wait_for_extrinsic() {
  if (s_.tf_static_topic.empty() || !s_.has_imu() || s_.extrinsic_wait <= 0.0) return std::nullopt;
  spdlog::info("{}: subscribed; waiting up to {:.1f} s for the first messages and the extrinsic on {}", o_.description,
               s_.extrinsic_wait, s_.tf_static_topic);
  std::unique_lock<std::mutex> lock(mutex_);
  const auto until = Clock::now() + std::chrono::duration<double>(s_.extrinsic_wait);
  std::optional<Isometry3> T;
  while (!(T = connected()) && Clock::now() < until && !stopping()) ready_.wait_for(lock, kPoll);
  if (T) {
    spdlog::info("{}: extrinsic {} -> {} from {}", o_.description, imu_frame_, lidar_frame_, s_.tf_static_topic);
  } else {
    spdlog::warn(
        "{}: after {:.1f} s, {} has no transforms from the IMU's frame '{}' to the clouds' '{}': the pipeline's "
        "extrinsics are used (else identity)",
        o_.description, s_.extrinsic_wait, s_.tf_static_topic, imu_frame_, lidar_frame_);
  }
  return T;
}

std::optional<Isometry3> LiveEventQueue::connected() const {
  if (imu_frame_.empty() || lidar_frame_.empty()) return std::nullopt;
  if (imu_frame_ == lidar_frame_) return Isometry3::Identity();
  return tf_.lookup(imu_frame_, lidar_frame_);
}

bool LiveEventQueue::too_late(double stamp, double stream_emitted) {
  if (stamp >= emitted_) {
    // After the stream started over, the old one's tail (the other topic's last messages,
    // delivered after the jump) is far ahead of the new stream: dropped, not taken for data.
    if (latest_ >= tail_from_) tail_from_ = INFINITY;
    if (stamp >= tail_from_ && stamp - latest_ > s_.jump_back) return drop_late(stamp, emitted_);
    return false;
  }
  if (emitted_ - stamp >= s_.jump_back && s_.jump_back > 0.0) {
    start_over(stamp);
    return false;
  }
  // Behind the other stream only: a cloud that a driver publishes once its sweep is complete,
  // after the IMU samples of the sweep went on (the session's deskew gate waits for those anyway).
  if (stamp >= stream_emitted) return false;
  return drop_late(stamp, stream_emitted);
}

bool LiveEventQueue::drop_late(double stamp, double handed_on) {
  if (late_++ == 0)
    spdlog::warn(
        "{}: a message stamped {:.6f} s, before what its topic already handed on ({:.6f} s): dropped (and any "
        "more, counted)",
        o_.description, stamp, handed_on);
  return true;
}

// The stream jumped back: what still waits is the old stream's, and the new one is handed on.
void LiveEventQueue::start_over(double stamp) {
  spdlog::warn(
      "{}: a message stamped {:.3f} s, {:.3f} s before what was handed on: the stream started over (a bag "
      "looping, a driver restarted); {} waiting messages of the old one dropped",
      o_.description, stamp, emitted_ - stamp, scans_.size() + imu_.size());
  late_ += scans_.size() + imu_.size();
  scans_.clear();
  imu_.clear();
  ++jumps_;
  tail_from_ = std::max(emitted_, latest_) - s_.jump_back;
  emitted_ = emitted_scan_ = emitted_imu_ = -INFINITY;
  latest_ = stamp;
}

void LiveEventQueue::decide_acc_unit() {
  acc_scale_ = accelerometer_scale(norms_);
  acc_decided_ = true;
  if (acc_scale_ != 1.0)
    spdlog::info("{}: reads about 1 at its start: accelerometer taken in g (acc_unit: m/s2 to override)", s_.imu_topic);
}

// Once kClockScans scans came (with IMU samples meanwhile): the lidar's clock against the IMU's,
// each stream's stamps against their arrival here. Transport and driver delays differ by
// milliseconds; a lidar stamped by another computer's clock, or with its own time since power-on,
// by seconds or more. Called with the mutex held.
void LiveEventQueue::compare_clocks() {
  if (lidar_lead_.size() < kClockScans || imu_lead_.size() < kClockScans) return;
  const double offset = median_of(lidar_lead_) - median_of(imu_lead_);
  clock_offset_ = offset;
  lidar_lead_ = {};
  imu_lead_ = {};
  if (std::abs(offset) > s_.clock_tolerance) {
    spdlog::warn(
        "{}: the lidar's stamps are {:.3f} s {} the IMU's for what arrives together (over the first {} scans): their "
        "clocks disagree. Set the source's lidar_time_offset: {:.3f} (added to the clouds' stamps) if the offset is "
        "fixed, or synchronise the clocks (PTP, the driver's time source)",
        s_.points_topic, std::abs(offset), offset > 0.0 ? "ahead of" : "behind", kClockScans,
        s_.lidar_time_offset - offset);
  } else {
    spdlog::info("{} against {}: the clocks differ by {:+.3f} s (stamps against arrival over the first {} scans), within "
                 "clock_tolerance ({:.2f} s)",
                 s_.points_topic, s_.imu_topic, offset, kClockScans, s_.clock_tolerance);
  }
}

std::optional<double> LiveEventQueue::clock_offset() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return clock_offset_;
}

// The earliest queued event, when the other stream has caught up with it (or it has waited
// reorder_window), or whatever is left when flushing. Called with the mutex held.
bool LiveEventQueue::pop_ready(Event& event, bool flush) {
  if (!operator_events_.empty()) {
    AuxMeasurement aux = std::move(operator_events_.front());
    operator_events_.pop_front();
    aux.stamp = std::isfinite(emitted_) ? emitted_ : 0.0;  // in order with what was handed on
    event = std::move(aux);
    return true;
  }
  const bool imu_stream = s_.has_imu();
  if (imu_stream && s_.acc_unit == "auto" && !acc_decided_) {
    if (!flush) return false;  // still learning the unit
    decide_acc_unit();
  }
  const bool have_scan = !scans_.empty(), have_imu = !imu_.empty();
  if (!have_scan && !have_imu) return false;
  const double scan_t = have_scan ? scans_.front().cloud->stamp : INFINITY;
  const double imu_t = have_imu ? imu_.front().stamp : INFINITY;
  const bool scan_first = scan_t < imu_t;  // at the same stamp the IMU sample goes first, as in the bag sources
  const double t = scan_first ? scan_t : imu_t;
  // The other stream has something later (it cannot overtake any more), or this waited long enough.
  const bool caught_up = !imu_stream || (scan_first ? have_imu : have_scan) || latest_ - t >= s_.reorder_window;
  if (!flush && !caught_up) return false;
  if (scan_first) {
    Scan scan = std::move(scans_.front());
    scans_.pop_front();
    scan.index = scans_out_++;
    scan.dropped_before = drops_since_handed_;
    drops_since_handed_ = 0;
    event = std::move(scan);
    emitted_scan_ = t;
  } else {
    ImuSample sample = imu_.front();
    imu_.pop_front();
    sample.acc *= acc_scale_;
    event = sample;
    emitted_imu_ = t;
  }
  emitted_ = std::max(emitted_, t);
  return true;
}

void LiveEventQueue::report_end(const std::string& why) {
  if (reported_end_) return;
  reported_end_ = true;
  const std::size_t lost = o_.lost_messages ? o_.lost_messages() : 0;
  spdlog::info(
      "{}: {}; received {} scans and {} IMU samples; {} scans {}; dropped: {} scans (behind), {} late messages, {} "
      "broken clouds, {} non-finite IMU samples, {} points; {} jumps back",
      o_.description, why, received_scans_, received_imu_, lost, o_.lost_how, dropped_scans_, late_, bad_clouds_, bad_imu_,
      dropped_points_, jumps_);
}

}  // namespace tether
