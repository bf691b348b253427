// What a live source (a robot's drivers over ROS 1, ROS 2 or anything else that calls back on
// threads of its own) needs between the callbacks and Source::next(): its shared parameters and
// the queue that hands the events on in stamp order.
//
//   struct MySettings : LiveTopicSettings { std::string node_name; };
//   SettingsTable<MySettings> t;
//   add_live_topic_keys(t, RosVersion::kRos2);
//   ...
//   queue_.emplace(settings, options);           // in configure(), before the callbacks start
//   queue_->add_scan(cloud, frame_id);           // from the callbacks, on any thread
//   return queue_->next(event);                  // in Source::next()
//
// The queue's rules, which source/ros1 and source/ros2 document for their users:
//  - an event is released once the other stream has caught up with it, or `reorder_window` (of
//    header time) after it when that stream is silent; at the same stamp the IMU sample goes first;
//  - while the accelerometer's unit is being learnt (acc_unit auto: the first kLiveUnitSamples
//    samples), nothing is handed on;
//  - falling behind: beyond `max_pending_scans` waiting scans the oldest is dropped, never an IMU
//    sample;
//  - a message stamped before what its own topic handed on is dropped (one behind the other topic
//    only goes on: a cloud published once its sweep is complete, after the sweep's IMU samples),
//    and one `jump_back` seconds or more before what was handed on means the stream has started
//    over (a bag replayed from its start, a driver restarted with an older clock): what still
//    waits is dropped and the new stream is handed on, for the session to reset on; the old
//    stream's tail, delivered after the jump, is dropped too;
//  - clocks: `lidar_time_offset` is added to every cloud's stamp (a lidar whose clock is behind the
//    IMU's); the first kClockScans scans and the IMU samples meanwhile compare stamp with arrival
//    (the sweep's end for a cloud with point times): an offset between the two clocks beyond
//    `clock_tolerance` is reported, with the setting that would correct it;
//  - an operator's events (initial_pose, relocalize: the session's own aux kinds) go out next,
//    stamped in order with what was handed on;
//  - the end: the run's stop, `alive` turning false, or `end_after_idle` seconds without a
//    message once data has come; what waits is flushed first.
// Every drop is counted and warned about once; the end is reported with all counts.
//
// Threading: every member function may be called from any thread; the queue has its own mutex.
// next() and wait_for_extrinsic() block (polling the stop flag every 50 ms).
#pragma once

#include <tether/point_fields.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/settings_table.hpp>
#include <tether/status.hpp>
#include <tether/topic_keys.hpp>
#include <tether/types.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

namespace tether {

/// How a live source reads its topics: the keys source/ros1 and source/ros2 share.
struct LiveTopicSettings {
  std::string points_topic = "/points";
  std::string imu_topic = "/imu";  ///< "none": scans only
  int points_queue = 5;            ///< the transport's queue of clouds (messages)
  int imu_queue = 400;
  std::string point_time = "auto";
  std::string stamp_at = "auto";
  std::string acc_unit = "auto";
  double reorder_window = 0.0;  ///< [s] of header time
  int max_pending_scans = 3;
  double end_after_idle = 0.0;  ///< [s]; 0: never
  double jump_back = 1.0;       ///< [s] this far before what was handed on, a message starts the stream over
  std::string tf_static_topic = "/tf_static";
  std::string initial_pose_topic = "/initialpose";
  std::vector<double> base_in_imu = {0, 0, 0, 0, 0, 0, 1};
  double extrinsic_wait = 10.0;  ///< [s] the start waits for the extrinsic from tf_static_topic; 0: no wait
  double lidar_time_offset = 0.0;  ///< [s] added to every cloud's stamp (the lidar's clock behind the IMU's)
  double clock_tolerance = 0.2;    ///< [s] a larger offset between the lidar's and the IMU's clocks is reported

  bool has_imu() const { return imu_topic != "none"; }
};

/// Declares LiveTopicSettings's keys in the table of a struct derived from it.
template <class S>
void add_live_topic_keys(SettingsTable<S>& t, RosVersion ros) {
  static_assert(std::is_base_of_v<LiveTopicSettings, S>, "the settings must derive from LiveTopicSettings");
  using L = LiveTopicSettings;
  const std::string tf = ros_type(ros, "tf2_msgs", "TFMessage");
  t.add("points_topic", "", ros_type(ros, "sensor_msgs", "PointCloud2") + " topic", &L::points_topic);
  t.add("imu_topic", "", ros_type(ros, "sensor_msgs", "Imu") + " topic (none: scans only)", &L::imu_topic);
  const std::string queue = ros == RosVersion::kRos2 ? "DDS reader history" : "roscpp subscriber queue";
  t.add("points_queue", "", queue + " of the clouds (messages)", &L::points_queue).range(1, 1000);
  t.add("imu_queue", "", queue + " of the IMU samples", &L::imu_queue).range(1, 100000);
  t.add("point_time", "", "per-point time field: auto (t, time, offset_time, timestamp, time_offset), none, or a field name",
        &L::point_time);
  t.add_enum("stamp_at", {"auto", "start", "end"},
             "what a cloud's header stamp marks when its time field is relative: the sweep's start (auto) or end", &L::stamp_at);
  t.add_enum("acc_unit", {"auto", "m/s2", "g"}, "accelerometer unit; auto: g when the first samples read about 1", &L::acc_unit);
  t.add("reorder_window", "s",
        "how long an event waits for the other stream to catch up (an IMU sample's wait adds to every frame's latency; "
        "a cloud behind the IMU goes on all the same)",
        &L::reorder_window)
      .range(0.0, 10.0);
  t.add("max_pending_scans", "", "scans waiting for the estimator beyond which the oldest is dropped", &L::max_pending_scans)
      .range(1, 1000);
  t.add("jump_back", "s",
        "a message stamped this much before what was handed on starts the stream over (a bag looping, a driver "
        "restarted); one less late is dropped",
        &L::jump_back)
      .at_least(0.0);
  t.add("end_after_idle", "s", "end the stream after this long without a message (0: never)", &L::end_after_idle).at_least(0.0);
  t.add("tf_static_topic", "",
        tf + " topic (" + (ros == RosVersion::kRos2 ? "transient local" : "latched") +
            ") whose transforms give the IMU-to-lidar extrinsic (\"\": none)",
        &L::tf_static_topic);
  t.add("initial_pose_topic", "",
        ros_type(ros, "geometry_msgs", "PoseWithCovarianceStamped") +
            " of an operator's \"you are here\" (RViz's 2D Pose Estimate; \"\": none)",
        &L::initial_pose_topic);
  t.add("base_in_imu", "m",
        "the frame whose pose initial_pose_topic gives, in the IMU frame: [x y z qx qy qz qw] or [x y z roll pitch yaw]",
        &L::base_in_imu);
  t.add("extrinsic_wait", "s",
        "how long the start waits for the first cloud, IMU sample and static transforms that connect their frames "
        "(0: no wait; the pipeline's extrinsics, else identity)",
        &L::extrinsic_wait)
      .range(0.0, 600.0);
  t.add("lidar_time_offset", "s",
        "added to every cloud's stamp: how far the lidar's clock is behind the IMU's (the start reports an offset it "
        "sees)",
        &L::lidar_time_offset)
      .range(-1e6, 1e6);
  t.add("clock_tolerance", "s",
        "an offset between the lidar's and the IMU's clocks (stamps against arrival, over the first scans) beyond this "
        "is reported",
        &L::clock_tolerance)
      .at_least(0.0);
}

/// Scans (and the IMU samples that arrive meanwhile) over which the clocks are compared.
constexpr std::size_t kClockScans = 10;

/// A live stream holds everything back until the accelerometer's unit is known: fewer samples than
/// a recording's look-ahead takes (a tenth of a second at 200 Hz), the median of which tells 1 g
/// from 9.8 m/s^2 all the same.
constexpr std::size_t kLiveUnitSamples = 20;

/// What the queue needs besides the settings.
struct LiveQueueOptions {
  std::string description;                       ///< names the source in the log ("ros2 domain 0 (...)")
  Isometry3 T_imu_base = Isometry3::Identity();  ///< base_in_imu, parsed: what an operator's pose is of
  const std::atomic<bool>* stop = nullptr;       ///< the run's stop (ModuleContext::stop)
  std::function<bool()> alive;                   ///< false: the transport is gone (ros::ok); empty: always alive
  /// Messages the transport lost before any callback saw them, read at the end, with how they are
  /// known ("lost in the subscriber queue (header.seq gaps)").
  std::function<std::size_t()> lost_messages;
  std::string lost_how = "lost on the way";
};

class LiveEventQueue {
 public:
  LiveEventQueue(const LiveTopicSettings& settings, LiveQueueOptions options);

  /// A received sensor_msgs PointCloud2, decoded here with the settings' point_time and stamp_at
  /// (the SDK's decode_packed_cloud, as the bag sources do). One that cannot be decoded is dropped
  /// and counted, not the end of the run.
  void add_cloud(const PackedCloud& packed, const std::string& frame_id);
  /// A scan decoded by the caller (its stamp is cloud->stamp) and the frame it came in.
  void add_scan(PointCloudPtr cloud, const std::string& frame_id);
  /// An IMU sample with the accelerometer as received (the unit is applied on the way out).
  void add_imu(const ImuSample& sample, const std::string& frame_id);
  /// A static transform (parent -> child) for the extrinsic; non-finite ones are ignored.
  void add_static_transform(const std::string& parent, const std::string& child, const Isometry3& T_parent_child);
  /// An operator's "you are here" of the base frame, and its covariance (ROS's order: x y z, then
  /// rotations about x y z): the session's initial_pose event.
  void add_operator_pose(const Isometry3& T_world_base, const Matrix6& covariance);
  /// An operator's request for a re-localization on the whole map, received on `via` (a service's
  /// name): the session's relocalize event.
  void add_relocalize_request(const std::string& via);

  /// Blocks until an event is ready; kEndOfStream at the end (see above).
  Status next(Event& event);

  /// Waits up to extrinsic_wait for the first cloud and IMU sample, whose frame_ids name the
  /// frames, and for static transforms that connect them; meanwhile the data queues. nullopt (and
  /// a warning) when they did not come, or when the settings ask for no wait.
  std::optional<Isometry3> wait_for_extrinsic();

  /// The lidar's clock minus the IMU's [s], as the first kClockScans scans' stamps against their
  /// arrival tell (the median of stamp minus arrival, lidar minus IMU); nullopt until then, and
  /// without an IMU.
  std::optional<double> clock_offset() const;

 private:
  using Clock = std::chrono::steady_clock;

  void queue_scan(PointCloudPtr cloud, const std::string& frame_id, Clock::time_point received);
  void touch(const std::string& frame_id, std::string& frame);
  bool stopping() const;
  bool too_late(double stamp, double stream_emitted);
  bool drop_late(double stamp, double handed_on);
  void start_over(double stamp);
  void decide_acc_unit();
  void compare_clocks();
  bool pop_ready(Event& event, bool flush);
  std::optional<Isometry3> connected() const;
  void report_end(const std::string& why);

  const LiveTopicSettings s_;
  const LiveQueueOptions o_;

  mutable std::mutex mutex_;  ///< guards everything below: the callbacks fill, next() empties
  std::condition_variable ready_;
  std::deque<Scan> scans_;
  std::deque<ImuSample> imu_;
  std::deque<AuxMeasurement> operator_events_;
  double latest_ = -INFINITY;    ///< the latest stamp received
  double emitted_ = -INFINITY;   ///< the latest stamp handed on
  double emitted_scan_ = -INFINITY, emitted_imu_ = -INFINITY;  ///< the same, per stream
  double tail_from_ = INFINITY;  ///< after a jump back: the old stream's tail is stamped from here
  Clock::time_point last_message_;
  bool have_data_ = false;
  double acc_scale_ = 1.0;
  bool acc_decided_ = false;
  std::vector<double> norms_;
  StaticTransforms tf_;
  std::string lidar_frame_, imu_frame_;  ///< the first messages' frame_ids
  std::uint64_t scans_out_ = 0;          ///< the index of the next scan handed on
  std::size_t received_scans_ = 0, received_imu_ = 0;
  std::vector<double> lidar_lead_, imu_lead_;  ///< stamp minus arrival [s], for compare_clocks()
  std::optional<double> clock_offset_;
  std::uint32_t drops_since_handed_ = 0;  ///< dropped since the last scan handed on (Scan::dropped_before)
  std::size_t dropped_scans_ = 0, late_ = 0, bad_clouds_ = 0, bad_imu_ = 0, dropped_points_ = 0, jumps_ = 0;
  bool reported_end_ = false;
};

}  // namespace tether
