// source/ros1: live scans and IMU samples from a ROS 1 master (Debian's roscpp), for a robot: the
// daemon runs `tether run` on a pipeline whose source is this module.
//
//  - points: sensor_msgs/PointCloud2, decoded by the SDK's decode_packed_cloud (the drivers'
//    per-point time fields, `point_time`, `stamp_at`), as the bag sources do;
//  - IMU: sensor_msgs/Imu, the accelerometer in m/s^2 or g (`acc_unit`; auto: the first samples
//    tell);
//  - callbacks run on a spinner thread of their own and queue the events; next() hands them to the
//    pipeline in stamp order: an event is released once the other stream has caught up with it
//    (or `reorder_window` later, when that stream is silent).
//  - Falling behind: when more than `max_pending_scans` scans wait for the pipeline, the oldest is
//    dropped (never an IMU sample), counted and warned about; a message stamped before what was
//    already handed on is dropped and counted, unless it is `jump_back` seconds or more before it:
//    then the stream has started over (a bag replayed from its start, a driver restarted with an
//    older clock), what still waits is dropped and the new stream is handed on, for the session
//    to reset on (tether/engine/session.hpp, LiveSettings); the old stream's tail, delivered
//    after the jump, is dropped too.
//  - Control: an operator's pose on `initial_pose_topic` and a std_srvs/Trigger service
//    (`relocalize_service`, in the node's namespace) go out as the session's own aux events
//    (initial_pose, relocalize: tether/engine/session.hpp), ahead of the data.
//  - The end: the run's stop (Ctrl-C, SIGTERM: ModuleContext::stop), the master shutting the node
//    down, or `end_after_idle` seconds without a message once data has come (for replays).
// The node is `node_name` (ros::init once per process, without ROS's own SIGINT handler: the run
// owns the signals). ROS_MASTER_URI and ROS_IP/ROS_HOSTNAME come from the environment.
#include <tether/log.hpp>
#include <tether/point_fields.hpp>
#include <tether/pose_config.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/settings_table.hpp>
#include <tether/source.hpp>

#include "ros1_init.hpp"

#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace tether {
namespace {

struct Ros1SourceSettings {
  std::string node_name = "tether";
  std::string points_topic = "/points";
  std::string imu_topic = "/imu";  ///< "none": scans only
  int points_queue = 4;            ///< roscpp's subscriber queues (messages)
  int imu_queue = 400;
  std::string point_time = "auto";
  std::string stamp_at = "auto";
  std::string acc_unit = "auto";
  double reorder_window = 0.05;  ///< [s] of header time
  int max_pending_scans = 3;
  double end_after_idle = 0.0;  ///< [s]; 0: never
  double jump_back = 1.0;       ///< [s] this far before what was handed on, a message starts the stream over
  std::string tf_static_topic = "/tf_static";
  std::string initial_pose_topic = "/initialpose";
  std::string relocalize_service = "relocalize";  ///< in the node's namespace: /<node_name>/relocalize
  std::vector<double> base_in_imu = {0, 0, 0, 0, 0, 0, 1};
  double extrinsic_wait = 10.0;  ///< [s] configure() waits for the extrinsic from tf_static_topic; 0: no wait
};

// A live stream holds everything back until the accelerometer's unit is known: fewer samples
// than a recording's look-ahead takes (a tenth of a second at 200 Hz), the median of which tells
// 1 g from 9.8 m/s^2 all the same.
constexpr std::size_t kLiveUnitSamples = 20;

double seconds(const ros::Time& t) { return static_cast<double>(t.sec) + 1e-9 * static_cast<double>(t.nsec); }

class Ros1Source : public Source {
 public:
  static const SettingsTable<Ros1SourceSettings>& settings_table() {
    using S = Ros1SourceSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("node_name", "", "the ROS node's name (the first ROS 1 module of a run names it)", &S::node_name);
      t.add("points_topic", "", "sensor_msgs/PointCloud2 topic", &S::points_topic);
      t.add("imu_topic", "", "sensor_msgs/Imu topic (none: scans only)", &S::imu_topic);
      t.add("points_queue", "", "roscpp subscriber queue of the clouds", &S::points_queue).range(1, 1000);
      t.add("imu_queue", "", "roscpp subscriber queue of the IMU samples", &S::imu_queue).range(1, 100000);
      t.add("point_time", "",
            "per-point time field: auto (t, time, offset_time, timestamp, time_offset), none, or a field name",
            &S::point_time);
      t.add_enum("stamp_at", std::vector<std::pair<std::string, std::string>>{{"auto", "auto"}, {"start", "start"}, {"end", "end"}},
                 "what a cloud's header stamp marks when its time field is relative: the sweep's start (auto) or end",
                 &S::stamp_at);
      t.add_enum("acc_unit", std::vector<std::pair<std::string, std::string>>{{"auto", "auto"}, {"m/s2", "m/s2"}, {"g", "g"}},
                 "accelerometer unit; auto: g when the first samples read about 1", &S::acc_unit);
      t.add("reorder_window", "s", "how long an event waits for the other stream to catch up", &S::reorder_window)
          .range(0.0, 10.0);
      t.add("max_pending_scans", "", "scans waiting for the estimator beyond which the oldest is dropped",
            &S::max_pending_scans)
          .range(1, 1000);
      t.add("jump_back", "s",
            "a message stamped this much before what was handed on starts the stream over (a bag looping, a driver "
            "restarted); one less late is dropped",
            &S::jump_back)
          .at_least(0.0);
      t.add("end_after_idle", "s", "end the stream after this long without a message (0: never)", &S::end_after_idle)
          .at_least(0.0);
      t.add("tf_static_topic", "",
            "tf2_msgs/TFMessage topic (latched) whose transforms give the IMU-to-lidar extrinsic (\"\": none)",
            &S::tf_static_topic);
      t.add("initial_pose_topic", "",
            "geometry_msgs/PoseWithCovarianceStamped of an operator's \"you are here\" (RViz's 2D Pose Estimate; \"\": none)",
            &S::initial_pose_topic);
      t.add("relocalize_service", "",
            "std_srvs/Trigger service, in the node's namespace, that asks for a re-localization on the whole map "
            "(needs a `global:` localizer; \"\": none)",
            &S::relocalize_service);
      t.add("base_in_imu", "m",
            "the frame whose pose initial_pose_topic gives, in the IMU frame: [x y z qx qy qz qw] or [x y z roll pitch yaw]",
            &S::base_in_imu);
      t.add("extrinsic_wait", "s",
            "how long the start waits for the first cloud, IMU sample and static transforms that connect their frames "
            "(0: no wait; the pipeline's extrinsics, else identity)",
            &S::extrinsic_wait)
          .range(0.0, 600.0);
      return t;
    }();
    return table;
  }

  ~Ros1Source() override {
    if (spinner_) spinner_->stop();
    points_sub_.shutdown();
    imu_sub_.shutdown();
    tf_sub_.shutdown();
    pose_sub_.shutdown();
    relocalize_srv_.shutdown();
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    try {
      T_imu_base_ = pose_from_numbers(s_.base_in_imu, params["base_in_imu"].location());
    } catch (const ConfigError& e) {
      return Status::error(Status::Code::kInvalidArgument, e.what());
    }
    stop_ = context.stop;
    if (Status s = ros1::init_ros(s_.node_name); !s) return s;
    nh_ = std::make_unique<ros::NodeHandle>();
    ros::SubscribeOptions points;
    points.init<sensor_msgs::PointCloud2>(s_.points_topic, static_cast<std::uint32_t>(s_.points_queue),
                                          [this](const sensor_msgs::PointCloud2ConstPtr& m) { on_cloud(*m); });
    points.callback_queue = &queue_;
    points.transport_hints = ros::TransportHints().tcpNoDelay();
    points_sub_ = nh_->subscribe(points);
    if (s_.imu_topic != "none") {
      ros::SubscribeOptions imu;
      imu.init<sensor_msgs::Imu>(s_.imu_topic, static_cast<std::uint32_t>(s_.imu_queue),
                                 [this](const sensor_msgs::ImuConstPtr& m) { on_imu(*m); });
      imu.callback_queue = &queue_;
      imu.transport_hints = ros::TransportHints().tcpNoDelay();
      imu_sub_ = nh_->subscribe(imu);
    }
    if (!s_.tf_static_topic.empty()) {
      ros::SubscribeOptions tf;
      tf.init<tf2_msgs::TFMessage>(s_.tf_static_topic, 100, [this](const tf2_msgs::TFMessageConstPtr& m) { on_tf(*m); });
      tf.callback_queue = &queue_;
      tf_sub_ = nh_->subscribe(tf);
    }
    if (!s_.initial_pose_topic.empty()) {
      ros::SubscribeOptions pose;
      pose.init<geometry_msgs::PoseWithCovarianceStamped>(
          s_.initial_pose_topic, 10, [this](const geometry_msgs::PoseWithCovarianceStampedConstPtr& m) { on_initial_pose(*m); });
      pose.callback_queue = &queue_;
      pose_sub_ = nh_->subscribe(pose);
    }
    if (!s_.relocalize_service.empty()) {
      ros::AdvertiseServiceOptions service;
      service.init<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
          s_.relocalize_service,
          [this](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) { return on_relocalize(response); });
      service.callback_queue = &queue_;
      private_nh_ = std::make_unique<ros::NodeHandle>("~");
      relocalize_srv_ = private_nh_->advertiseService(service);
    }
    acc_scale_ = s_.acc_unit == "g" ? kStandardGravity : 1.0;
    info_.description = "ros1 " + ros::master::getURI() + " (scans on " + s_.points_topic +
                        (s_.imu_topic == "none" ? ", no IMU" : ", IMU on " + s_.imu_topic) + ")";
    spinner_ = std::make_unique<ros::AsyncSpinner>(1, &queue_);
    spinner_->start();
    wait_for_extrinsic();
    return Status::ok();
  }

  SourceInfo info() const override { return info_; }

  Status next(Event& event) override {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      if (pop_ready(event, /*flush=*/false)) return Status::ok();
      const bool stopping = (stop_ != nullptr && stop_->load()) || !ros::ok();
      const bool idle = s_.end_after_idle > 0.0 && have_data_ &&
                        std::chrono::steady_clock::now() - last_message_ > std::chrono::duration<double>(s_.end_after_idle);
      if (stopping || idle) {
        if (pop_ready(event, /*flush=*/true)) return Status::ok();
        report_end(stopping ? "the run was stopped" : "no message for end_after_idle");
        return Status::error(Status::Code::kEndOfStream, "end of the live stream");
      }
      ready_.wait_for(lock, std::chrono::milliseconds(50));
    }
  }

 private:
  void on_cloud(const sensor_msgs::PointCloud2& m) {
    PackedCloud packed;
    packed.stamp = seconds(m.header.stamp);
    packed.height = m.height;
    packed.width = m.width;
    packed.point_step = m.point_step;
    packed.row_step = m.row_step;
    packed.is_bigendian = m.is_bigendian;
    for (const sensor_msgs::PointField& f : m.fields) packed.fields.push_back({f.name, f.offset, f.datatype, f.count});
    packed.data = m.data.data();
    packed.data_size = m.data.size();
    PointTimeOptions time;
    time.field = s_.point_time;
    time.stamp_at = s_.stamp_at;
    auto cloud = std::make_shared<PointCloud>();
    std::size_t dropped_points = 0;
    const Status s = decode_packed_cloud(packed, time, s_.points_topic, *cloud, dropped_points);
    const std::lock_guard<std::mutex> lock(mutex_);
    touch();
    ++received_scans_;
    // roscpp drops what overflows a subscriber's queue before any callback sees it; the header's
    // sequence numbers tell how many (publishers number their messages).
    if (received_scans_ > 1 && m.header.seq > last_seq_ + 1) lost_in_queue_ += m.header.seq - last_seq_ - 1;
    last_seq_ = m.header.seq;
    if (lidar_frame_.empty()) lidar_frame_ = m.header.frame_id;
    if (!s) {  // one broken message of a live stream: dropped, not the end of the run
      if (bad_clouds_++ == 0) spdlog::warn("{} (dropped, as any more: counted)", s.message());
      return;
    }
    dropped_points_ += dropped_points;
    if (too_late(packed.stamp)) return;
    // While the accelerometer's unit is being learnt (the first samples), nothing is handed on:
    // the scans of that second wait, and are not "behind".
    const bool learning = s_.imu_topic != "none" && s_.acc_unit == "auto" && !acc_decided_;
    if (!learning && scans_.size() >= static_cast<std::size_t>(s_.max_pending_scans)) {
      if (dropped_scans_++ == 0)
        spdlog::warn("{}: the estimator is behind: the oldest waiting scan dropped (and any more, counted)", s_.points_topic);
      scans_.pop_front();
    }
    Scan scan;
    scan.cloud = std::move(cloud);
    scans_.push_back(std::move(scan));
    latest_ = std::max(latest_, packed.stamp);
    ready_.notify_one();
  }

  // An operator's pose goes out as the next event, whatever its stamp says (RViz stamps it with its
  // own clock, which need not be the sensors').
  void on_initial_pose(const geometry_msgs::PoseWithCovarianceStamped& m) {
    const auto& p = m.pose.pose;
    Isometry3 T_world_base = Isometry3::Identity();
    T_world_base.translation() = Vector3(p.position.x, p.position.y, p.position.z);
    T_world_base.linear() =
        Eigen::Quaterniond(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z).normalized().toRotationMatrix();
    const Isometry3 T = T_world_base * T_imu_base_.inverse();
    const Eigen::Quaterniond q(T.linear());
    AuxMeasurement pose;
    pose.kind = "initial_pose";  // the session's own kind: tether/engine/session.hpp, kInitialPoseKind
    pose.value.resize(7);
    pose.value << T.translation(), q.x(), q.y(), q.z(), q.w();
    pose.covariance = Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(m.pose.covariance.data());
    const std::lock_guard<std::mutex> lock(mutex_);
    operator_events_.push_back(std::move(pose));
    spdlog::info("{}: an operator's pose on {}: x {:.2f} y {:.2f}", info_.description, s_.initial_pose_topic,
                 T.translation().x(), T.translation().y());
    ready_.notify_one();
  }

  // The service only hands the request on: whether the session can re-localize, it says in its log.
  bool on_relocalize(std_srvs::Trigger::Response& response) {
    AuxMeasurement ask;
    ask.kind = "relocalize";  // the session's own kind: tether/engine/session.hpp, kRelocalizeKind
    const std::lock_guard<std::mutex> lock(mutex_);
    operator_events_.push_back(std::move(ask));
    spdlog::info("{}: re-localization asked on {}", info_.description, relocalize_srv_.getService());
    ready_.notify_one();
    response.success = true;
    response.message = "re-localization requested: searched at the next frame (needs a `global:` localizer)";
    return true;
  }

  void on_tf(const tf2_msgs::TFMessage& m) {
    const std::lock_guard<std::mutex> lock(mutex_);
    for (const geometry_msgs::TransformStamped& t : m.transforms) {
      Isometry3 T = Isometry3::Identity();
      const auto& r = t.transform.rotation;
      T.linear() = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
      T.translation() = Vector3(t.transform.translation.x, t.transform.translation.y, t.transform.translation.z);
      if (T.matrix().allFinite()) tf_.add(t.header.frame_id, t.child_frame_id, T);
    }
    ready_.notify_one();
  }

  // The extrinsic a robot publishes: its static transforms from the IMU's frame to the clouds'.
  // Waits (extrinsic_wait) for the first cloud and IMU sample, whose frame_ids name the frames,
  // and for transforms that connect them; meanwhile the data queues.
  void wait_for_extrinsic() {
    if (s_.tf_static_topic.empty() || s_.imu_topic == "none" || s_.extrinsic_wait <= 0.0) return;
    spdlog::info("{}: subscribed; waiting up to {:.1f} s for the first messages and the extrinsic on {}", info_.description,
                 s_.extrinsic_wait, s_.tf_static_topic);
    std::unique_lock<std::mutex> lock(mutex_);
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(s_.extrinsic_wait);
    std::optional<Isometry3> T;
    while (!(T = connected()) && std::chrono::steady_clock::now() < until && !(stop_ != nullptr && stop_->load()) &&
           ros::ok())
      ready_.wait_for(lock, std::chrono::milliseconds(50));
    if (T) {
      info_.T_imu_lidar = *T;
      spdlog::info("{}: extrinsic {} -> {} from {}", info_.description, imu_frame_, lidar_frame_, s_.tf_static_topic);
    } else {
      spdlog::warn("{}: after {:.1f} s, {} has no transforms from the IMU's frame '{}' to the clouds' '{}': the pipeline's "
                   "extrinsics are used (else identity)",
                   info_.description, s_.extrinsic_wait, s_.tf_static_topic, imu_frame_, lidar_frame_);
    }
  }

  std::optional<Isometry3> connected() const {
    if (imu_frame_.empty() || lidar_frame_.empty()) return std::nullopt;
    if (imu_frame_ == lidar_frame_) return Isometry3::Identity();
    return tf_.lookup(imu_frame_, lidar_frame_);
  }

  void on_imu(const sensor_msgs::Imu& m) {
    ImuSample sample;
    sample.stamp = seconds(m.header.stamp);
    sample.acc = Vector3(m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z);
    sample.gyro = Vector3(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z);
    const std::lock_guard<std::mutex> lock(mutex_);
    touch();
    if (received_imu_++ == 0) imu_frame_ = m.header.frame_id;
    if (!sample.acc.allFinite() || !sample.gyro.allFinite()) {
      if (bad_imu_++ == 0) spdlog::warn("{}: non-finite IMU sample dropped (and any more, counted)", s_.imu_topic);
      return;
    }
    if (too_late(sample.stamp)) return;
    if (s_.acc_unit == "auto" && !acc_decided_) {  // the unit is decided before the first sample is handed on
      norms_.push_back(sample.acc.norm());
      if (norms_.size() >= kLiveUnitSamples) decide_acc_unit();
    }
    imu_.push_back(sample);
    latest_ = std::max(latest_, sample.stamp);
    ready_.notify_one();
  }

  void touch() {
    last_message_ = std::chrono::steady_clock::now();
    have_data_ = true;
  }

  bool too_late(double stamp) {
    if (stamp >= emitted_) {
      // After the stream started over, the old one's tail (the other topic's last messages,
      // delivered after the jump) is far ahead of the new stream: dropped, not taken for data.
      if (latest_ >= tail_from_) tail_from_ = INFINITY;
      if (stamp >= tail_from_ && stamp - latest_ > s_.jump_back) return drop_late(stamp);
      return false;
    }
    if (emitted_ - stamp >= s_.jump_back && s_.jump_back > 0.0) {
      start_over(stamp);
      return false;
    }
    return drop_late(stamp);
  }

  bool drop_late(double stamp) {
    if (late_++ == 0)
      spdlog::warn("{}: a message stamped {:.6f} s, out of order with what was already handed on ({:.6f} s): dropped (and "
                   "any more, counted)",
                   info_.description, stamp, emitted_);
    return true;
  }

  // The stream jumped back: what still waits is the old stream's, and the new one is handed on.
  void start_over(double stamp) {
    spdlog::warn("{}: a message stamped {:.3f} s, {:.3f} s before what was handed on: the stream started over (a bag "
                 "looping, a driver restarted); {} waiting messages of the old one dropped",
                 info_.description, stamp, emitted_ - stamp, scans_.size() + imu_.size());
    late_ += scans_.size() + imu_.size();
    scans_.clear();
    imu_.clear();
    ++jumps_;
    tail_from_ = std::max(emitted_, latest_) - s_.jump_back;
    emitted_ = -INFINITY;
    latest_ = stamp;
  }

  void decide_acc_unit() {
    acc_scale_ = accelerometer_scale(norms_);
    acc_decided_ = true;
    if (acc_scale_ != 1.0)
      spdlog::info("{}: reads about 1 at its start: accelerometer taken in g (acc_unit: m/s2 to override)", s_.imu_topic);
  }

  // The earliest queued event, when the other stream has caught up with it (or it has waited
  // reorder_window), or whatever is left when flushing. Called with the mutex held.
  bool pop_ready(Event& event, bool flush) {
    if (!operator_events_.empty()) {
      AuxMeasurement aux = std::move(operator_events_.front());
      operator_events_.pop_front();
      aux.stamp = std::isfinite(emitted_) ? emitted_ : 0.0;  // in order with what was handed on
      event = std::move(aux);
      return true;
    }
    const bool imu_stream = s_.imu_topic != "none";
    if (imu_stream && s_.acc_unit == "auto" && !acc_decided_ && !flush) return false;  // still learning the unit
    if (imu_stream && s_.acc_unit == "auto" && !acc_decided_) decide_acc_unit();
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
      event = std::move(scan);
    } else {
      ImuSample sample = imu_.front();
      imu_.pop_front();
      sample.acc *= acc_scale_;
      event = sample;
    }
    emitted_ = t;
    return true;
  }

  void report_end(const std::string& why) {
    if (reported_end_) return;
    reported_end_ = true;
    spdlog::info("{}: {}; received {} scans and {} IMU samples; {} scans lost in the subscriber queue (header.seq gaps); "
                 "dropped: {} scans (behind), {} late messages, {} broken clouds, {} non-finite IMU samples, {} points; "
                 "{} jumps back",
                 info_.description, why, received_scans_, received_imu_, lost_in_queue_, dropped_scans_, late_, bad_clouds_,
                 bad_imu_, dropped_points_, jumps_);
  }

  Ros1SourceSettings s_;
  SourceInfo info_;
  const std::atomic<bool>* stop_ = nullptr;
  std::unique_ptr<ros::NodeHandle> nh_, private_nh_;
  ros::CallbackQueue queue_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::Subscriber points_sub_, imu_sub_, tf_sub_, pose_sub_;
  ros::ServiceServer relocalize_srv_;
  Isometry3 T_imu_base_ = Isometry3::Identity();

  std::mutex mutex_;  ///< guards everything below: the spinner thread fills, next() empties
  std::condition_variable ready_;
  std::deque<Scan> scans_;
  std::deque<ImuSample> imu_;
  std::deque<AuxMeasurement> operator_events_;  ///< an operator's poses and re-localization requests
  double latest_ = -INFINITY;   ///< the latest stamp received
  double emitted_ = -INFINITY;  ///< the stamp of the last event handed on
  double tail_from_ = INFINITY;  ///< after a jump back: the old stream's tail is stamped from here
  std::chrono::steady_clock::time_point last_message_;
  bool have_data_ = false;
  double acc_scale_ = 1.0;
  bool acc_decided_ = false;
  std::vector<double> norms_;
  StaticTransforms tf_;
  std::string lidar_frame_, imu_frame_;  ///< the first messages' frame_ids
  std::uint64_t scans_out_ = 0;  ///< the index of the next scan handed on
  std::size_t received_scans_ = 0, received_imu_ = 0, lost_in_queue_ = 0;
  std::uint32_t last_seq_ = 0;
  std::size_t dropped_scans_ = 0, late_ = 0, bad_clouds_ = 0, bad_imu_ = 0, dropped_points_ = 0, jumps_ = 0;
  bool reported_end_ = false;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Source, tether::Ros1Source, "ros1", "0.1.0",
              "subscribes to live sensor_msgs/PointCloud2 and Imu on a ROS 1 master")
