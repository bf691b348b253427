#include <tether/log.hpp>
#include <tether/recorded_events.hpp>

#include <memory>
#include <utility>

namespace tether {

RecordedEvents::RecordedEvents(const RecordedTopicSettings& settings, std::string recording)
    : s_(settings), recording_(std::move(recording)), events_(settings.reorder_window) {
  acc_scale_ = s_.acc_unit == "g" ? kStandardGravity : 1.0;
}

// Drivers that publish the accelerometer in g (Livox among them) read about 1 at rest.
void RecordedEvents::set_acc_scale(const std::vector<double>& first_norms) {
  if (s_.acc_unit != "auto") return;
  acc_scale_ = accelerometer_scale(first_norms);
  if (acc_scale_ != 1.0)
    spdlog::info("{}: {} reads about 1 at its start: accelerometer taken in g (acc_unit: m/s2 to override)", recording_,
                 s_.imu_topic);
}

void RecordedEvents::set_frames(StaticTransforms tf, const std::string& imu_frame) {
  tf_ = std::move(tf);
  imu_frame_ = imu_frame;
}

void RecordedEvents::take_extrinsic(const std::string& lidar_frame, SourceInfo& info) const {
  if (const auto T = tf_.lookup(imu_frame_, lidar_frame); T && !imu_frame_.empty() && !lidar_frame.empty()) {
    info.T_imu_lidar = *T;
    spdlog::info("{}: extrinsic {} -> {} from {}", recording_, imu_frame_, lidar_frame, s_.tf_static_topic);
  } else {
    spdlog::warn("{}: {} does not connect the IMU's frame '{}' to the clouds' '{}'", recording_, s_.tf_static_topic, imu_frame_,
                 lidar_frame);
  }
}

Status RecordedEvents::add_cloud(const PackedCloud& packed, const std::string& where) {
  auto cloud = std::make_shared<PointCloud>();
  PointTimeOptions time;
  time.field = s_.point_time;
  time.stamp_at = s_.stamp_at;
  if (Status s = decode_packed_cloud(packed, time, where, *cloud, dropped_points_); !s) return s;
  const double stamp = cloud->stamp;
  Scan scan;
  scan.cloud = std::move(cloud);
  push(std::move(scan), stamp, where);
  return Status::ok();
}

void RecordedEvents::add_imu(ImuSample sample, const std::string& where) {
  if (!sample.acc.allFinite() || !sample.gyro.allFinite()) {  // one bad sample: a driver's glitch
    if (dropped_imu_++ == 0) spdlog::warn("{}: non-finite IMU sample dropped (and any more, counted)", where);
    return;
  }
  sample.acc *= acc_scale_;
  push(sample, sample.stamp, where);
}

void RecordedEvents::add_reference(ReferencePose ref, const std::string& child, const std::string& where) {
  ref.T_world_imu =
      ref.T_world_imu * child_to_imu(tf_, child, imu_frame_, recording_, s_.tf_static_topic, warned_reference_frame_);
  if (!ref.T_world_imu.matrix().allFinite()) {
    if (dropped_poses_++ == 0) spdlog::warn("{}: non-finite reference pose dropped (and any more, counted)", where);
    return;
  }
  push(ref, ref.stamp, where);
}

void RecordedEvents::add_reference_transforms(const std::vector<StampedTransform>& transforms, const std::string& where) {
  for (const StampedTransform& t : transforms) {
    if (t.child != s_.reference_frame) continue;
    ReferencePose ref;
    ref.stamp = t.stamp;
    ref.T_world_imu = t.T_parent_child;
    add_reference(ref, t.child, where);
  }
}

void RecordedEvents::push(Event event, double stamp, const std::string& where) {
  if (events_.push(std::move(event)) || events_.late() != 1) return;
  spdlog::warn(
      "{}: stamped {:.6f} s, more than reorder_window {:.2f} s before what was already emitted: dropped (and any "
      "more, counted)",
      where, stamp, s_.reorder_window);
}

Status RecordedEvents::end() const {
  if (events_.late() > 0)
    spdlog::warn("{}: dropped {} messages whose header stamps came more than reorder_window {:.2f} s late", recording_,
                 events_.late(), s_.reorder_window);
  if (dropped_points_ > 0)
    spdlog::warn("{}: dropped {} points with non-finite or out-of-range values in all", recording_, dropped_points_);
  if (dropped_imu_ > 0) spdlog::warn("{}: dropped {} non-finite IMU samples in all", recording_, dropped_imu_);
  if (dropped_poses_ > 0) spdlog::warn("{}: dropped {} non-finite reference poses in all", recording_, dropped_poses_);
  return Status::error(Status::Code::kEndOfStream, "end of bag");
}

}  // namespace tether
