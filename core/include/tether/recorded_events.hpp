// The events of a recording (a ROS 1 or ROS 2 bag) on their way out of its source: decoded
// messages put into header-stamp order (StampOrderedEvents), and what a recording can hold that is
// dropped rather than trusted, each kind warned about once with the message that had it, counted,
// and summed up at the end: non-finite points, IMU samples and reference poses, and messages more
// than reorder_window later than what already left.
//
//   events_ = RecordedEvents(settings_, path);       // in configure()
//   events_.set_acc_scale(accelerometer_scale(...));  // after reading the recording's start
//   while (!events_.ready()) { ...events_.add_imu(sample, where)... }
//   if (events_.pop(event)) return Status::ok();
//   return events_.end();                             // kEndOfStream, after the summary
#pragma once

#include <tether/point_fields.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/source.hpp>
#include <tether/status.hpp>
#include <tether/topic_keys.hpp>
#include <tether/types.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace tether {

class RecordedEvents {
 public:
  RecordedEvents() : RecordedEvents(RecordedTopicSettings{}, "") {}
  /// `recording` (the bag's path) names the source in the summary.
  RecordedEvents(const RecordedTopicSettings& settings, std::string recording);

  /// The accelerometer's unit, from the recording's first samples (acc_unit auto) or the
  /// settings: m/s^2 = reading * scale.
  void set_acc_scale(const std::vector<double>& first_norms);
  double acc_scale() const { return acc_scale_; }
  /// The recording's static transforms and the IMU samples' frame: references of another frame
  /// are carried to the IMU's.
  void set_frames(StaticTransforms tf, const std::string& imu_frame);
  /// The extrinsic, from those transforms to the clouds' frame: into `info` when they connect the
  /// two frames; said in the log either way.
  void take_extrinsic(const std::string& lidar_frame, SourceInfo& info) const;

  /// A PointCloud2, decoded with the settings' point_time and stamp_at; an error (naming `where`)
  /// for a cloud that cannot be.
  Status add_cloud(const PackedCloud& packed, const std::string& where);
  /// An IMU sample as recorded (the accelerometer is scaled here).
  void add_imu(ImuSample sample, const std::string& where);
  /// A reference pose of frame `child` (an Odometry's child_frame_id; "" for a PoseStamped, which
  /// is the IMU's): carried to the IMU frame by the static transforms.
  void add_reference(ReferencePose ref, const std::string& child, const std::string& where);
  /// A TFMessage on the reference topic: the transforms to reference_frame are its poses.
  void add_reference_transforms(const std::vector<StampedTransform>& transforms, const std::string& where);

  /// True when the earliest event cannot be overtaken any more: read more messages until then.
  bool ready() const { return events_.ready(); }
  /// The earliest event; false when none is left.
  bool pop(Event& event) { return events_.pop(event); }
  /// The end: the summary of what was dropped (warnings), then kEndOfStream.
  Status end() const;

 private:
  void push(Event event, double stamp, const std::string& where);

  RecordedTopicSettings s_;
  std::string recording_;
  StampOrderedEvents events_;
  double acc_scale_ = 1.0;
  StaticTransforms tf_;
  std::string imu_frame_;
  bool warned_reference_frame_ = false;
  std::size_t dropped_points_ = 0, dropped_imu_ = 0, dropped_poses_ = 0;
};

}  // namespace tether
