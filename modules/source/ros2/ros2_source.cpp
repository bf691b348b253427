// source/ros2: live scans and IMU samples from ROS 2 topics, over Cyclone DDS as a ROS 2 node's
// rmw (rmw_cyclonedds, Humble/Jazzy) would subscribe: no ROS 2 installation needed
// (ros2_common/ros2_dds.hpp). The same semantics as source/ros1:
//  - points: sensor_msgs/msg/PointCloud2, decoded by the SDK's decode_packed_cloud (the drivers'
//    per-point time fields, `point_time`, `stamp_at`), as the bag sources do;
//  - IMU: sensor_msgs/msg/Imu, the accelerometer in m/s^2 or g (`acc_unit`; auto: the first
//    samples tell);
//  - a thread of its own takes the samples as they arrive and queues the events; next() hands
//    them to the pipeline in stamp order: an event is released once the other stream has caught
//    up with it (or `reorder_window` later, when that stream is silent);
//  - falling behind, late messages and streams that start over: as source/ros1;
//  - an operator's pose on `initial_pose_topic` goes out as the session's initial_pose event;
//  - the extrinsic from /tf_static (transient local, as tf2_ros's static broadcaster publishes);
//  - the end: the run's stop (Ctrl-C, SIGTERM) or `end_after_idle` seconds without a message.
// QoS: the sensor data profile (best effort, keep last `points_queue` / `imu_queue`), which a
// reliable publisher matches too; `sensor_qos: reliable` asks reliable publishers for every
// message. Not here yet: ROS 2 services (the relocalize service of source/ros1).
#include <tether/log.hpp>
#include <tether/point_fields.hpp>
#include <tether/pose_config.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/settings_table.hpp>
#include <tether/source.hpp>

#include <ros2_dds.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace tether {
namespace {

struct Ros2SourceSettings {
  int domain_id = -1;  ///< -1: ROS_DOMAIN_ID, else 0
  std::string node_name = "tether_source";
  std::string ros_distro = "jazzy";  ///< the graph's GID layout: humble | jazzy
  std::string points_topic = "/points";
  std::string imu_topic = "/imu";  ///< "none": scans only
  int points_queue = 5;            ///< DDS reader history (messages)
  int imu_queue = 400;
  std::string sensor_qos = "best_effort";
  std::string sensor_durability = "volatile";
  std::string point_time = "auto";
  std::string stamp_at = "auto";
  std::string acc_unit = "auto";
  double reorder_window = 0.05;  ///< [s] of header time
  int max_pending_scans = 3;
  double end_after_idle = 0.0;  ///< [s]; 0: never
  double jump_back = 1.0;       ///< [s] this far before what was handed on, a message starts the stream over
  std::string tf_static_topic = "/tf_static";
  std::string initial_pose_topic = "/initialpose";
  std::vector<double> base_in_imu = {0, 0, 0, 0, 0, 0, 1};
  double extrinsic_wait = 10.0;  ///< [s] configure() waits for the extrinsic from tf_static_topic; 0: no wait
};

// A live stream holds everything back until the accelerometer's unit is known (source/ros1).
constexpr std::size_t kLiveUnitSamples = 20;

class Ros2Source : public Source {
 public:
  static const SettingsTable<Ros2SourceSettings>& settings_table() {
    using S = Ros2SourceSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("domain_id", "", "the DDS domain (-1: ROS_DOMAIN_ID, 0 without it)", &S::domain_id).range(-1, 232);
      t.add("node_name", "", "the ROS 2 node's name on the graph (ros2 node list)", &S::node_name);
      t.add_enum("ros_distro", std::vector<std::string>{"humble", "jazzy"},
                 "the ROS 2 graph's layout to announce the node in (humble: 24-byte GIDs; jazzy and since Iron: 16)",
                 &S::ros_distro);
      t.add("points_topic", "", "sensor_msgs/msg/PointCloud2 topic", &S::points_topic);
      t.add("imu_topic", "", "sensor_msgs/msg/Imu topic (none: scans only)", &S::imu_topic);
      t.add("points_queue", "", "DDS reader history of the clouds (messages)", &S::points_queue).range(1, 1000);
      t.add("imu_queue", "", "DDS reader history of the IMU samples", &S::imu_queue).range(1, 100000);
      t.add_enum("sensor_qos", std::vector<std::string>{"best_effort", "reliable"},
                 "QoS reliability of the points and IMU readers (ROS 2's sensor data profile: best_effort)", &S::sensor_qos);
      t.add_enum("sensor_durability", std::vector<std::string>{"volatile", "transient_local"},
                 "QoS durability of the points and IMU readers (transient_local: a transient local publisher's history "
                 "too)",
                 &S::sensor_durability);
      t.add("point_time", "", "per-point time field: auto (t, time, offset_time, timestamp, time_offset), none, or a field name",
            &S::point_time);
      t.add_enum("stamp_at", std::vector<std::string>{"auto", "start", "end"},
                 "what a cloud's header stamp marks when its time field is relative: the sweep's start (auto) or end",
                 &S::stamp_at);
      t.add_enum("acc_unit", std::vector<std::string>{"auto", "m/s2", "g"},
                 "accelerometer unit; auto: g when the first samples read about 1", &S::acc_unit);
      t.add("reorder_window", "s", "how long an event waits for the other stream to catch up", &S::reorder_window)
          .range(0.0, 10.0);
      t.add("max_pending_scans", "", "scans waiting for the estimator beyond which the oldest is dropped", &S::max_pending_scans)
          .range(1, 1000);
      t.add("jump_back", "s",
            "a message stamped this much before what was handed on starts the stream over (a bag looping, a driver "
            "restarted); one less late is dropped",
            &S::jump_back)
          .at_least(0.0);
      t.add("end_after_idle", "s", "end the stream after this long without a message (0: never)", &S::end_after_idle)
          .at_least(0.0);
      t.add("tf_static_topic", "",
            "tf2_msgs/msg/TFMessage topic (transient local) whose transforms give the IMU-to-lidar extrinsic (\"\": none)",
            &S::tf_static_topic);
      t.add("initial_pose_topic", "",
            "geometry_msgs/msg/PoseWithCovarianceStamped of an operator's \"you are here\" (RViz's 2D Pose Estimate; "
            "\"\": none)",
            &S::initial_pose_topic);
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

  ~Ros2Source() override {
    quit_ = true;
    if (thread_.joinable()) thread_.join();
    if (participant_ > 0) dds_delete(participant_);
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    try {
      T_imu_base_ = pose_from_numbers(s_.base_in_imu, params["base_in_imu"].location());
    } catch (const ConfigError& e) {
      return Status::error(Status::Code::kInvalidArgument, e.what());
    }
    const auto invalid = [&](const std::string& key, const std::string& why) {
      return Status::error(Status::Code::kInvalidArgument, params[key].location().to_string() + ": " + why);
    };
    const auto topic_name = [&](const std::string& key, const std::string& value, std::string& name) {
      name = ros2::dds_topic_name(value);
      return name.empty() ? invalid(key, "'" + value + "' is not a ROS 2 topic name") : Status::ok();
    };
    std::string points, imu, tf_static, initial_pose;
    if (Status s = topic_name("points_topic", s_.points_topic, points); !s) return s;
    if (s_.imu_topic != "none")
      if (Status s = topic_name("imu_topic", s_.imu_topic, imu); !s) return s;
    if (!s_.tf_static_topic.empty())
      if (Status s = topic_name("tf_static_topic", s_.tf_static_topic, tf_static); !s) return s;
    if (!s_.initial_pose_topic.empty())
      if (Status s = topic_name("initial_pose_topic", s_.initial_pose_topic, initial_pose); !s) return s;
    const int domain = ros2::domain_id(s_.domain_id);
    if (domain < 0)
      return invalid("domain_id", "-1 takes ROS_DOMAIN_ID, which is '" + std::string(std::getenv("ROS_DOMAIN_ID")) +
                                      "', no domain id (0..232)");
    stop_ = context.stop;
    participant_ = ros2::create_ros_participant(domain);
    if (participant_ < 0)
      return Status::error(Status::Code::kIoError, "source/ros2: no DDS participant on domain " + std::to_string(domain) + ": " +
                                                       dds_strretcode(participant_) + " (CYCLONEDDS_URI's configuration?)");
    const ros2::Reliability sensor = s_.sensor_qos == "reliable" ? ros2::Reliability::kReliable : ros2::Reliability::kBestEffort;
    const ros2::Durability durability =
        s_.sensor_durability == "transient_local" ? ros2::Durability::kTransientLocal : ros2::Durability::kVolatile;
    points_reader_ = make_reader(&sensor_msgs_msg_dds__PointCloud2__desc, points, sensor, durability, s_.points_queue);
    if (!imu.empty()) imu_reader_ = make_reader(&sensor_msgs_msg_dds__Imu__desc, imu, sensor, durability, s_.imu_queue);
    if (!tf_static.empty())
      tf_reader_ = make_reader(&tf2_msgs_msg_dds__TFMessage__desc, tf_static, ros2::Reliability::kReliable,
                               ros2::Durability::kTransientLocal, 100);
    if (!initial_pose.empty())
      pose_reader_ = make_reader(&geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, initial_pose,
                                 ros2::Reliability::kReliable, ros2::Durability::kVolatile, 10);
    for (const dds_entity_t e : {points_reader_, imu_reader_, tf_reader_, pose_reader_})
      if (e < 0)
        return Status::error(Status::Code::kIoError,
                             std::string("source/ros2: a DDS reader could not be made: ") + dds_strretcode(e));
    const dds_entity_t graph =
        ros2::announce_node(participant_, s_.node_name, {points_reader_, imu_reader_, tf_reader_, pose_reader_}, {},
                            s_.ros_distro == "humble" ? ros2::Distro::kHumble : ros2::Distro::kJazzy);
    if (graph < 0) spdlog::warn("source/ros2: the node is not on the ROS 2 graph: {}", dds_strretcode(graph));
    waitset_ = dds_create_waitset(participant_);
    for (const dds_entity_t r : {points_reader_, imu_reader_, tf_reader_, pose_reader_})
      if (r > 0) dds_waitset_attach(waitset_, dds_create_readcondition(r, DDS_ANY_STATE), r);
    acc_scale_ = s_.acc_unit == "g" ? kStandardGravity : 1.0;
    info_.description = "ros2 domain " + std::to_string(domain) + " (scans on " + s_.points_topic +
                        (s_.imu_topic == "none" ? ", no IMU" : ", IMU on " + s_.imu_topic) + ")";
    thread_ = std::thread([this] { run(); });
    wait_for_extrinsic();
    return Status::ok();
  }

  SourceInfo info() const override { return info_; }

  Status next(Event& event) override {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      if (pop_ready(event, /*flush=*/false)) return Status::ok();
      const bool stopping = stop_ != nullptr && stop_->load();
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
  dds_entity_t make_reader(const dds_topic_descriptor_t* type, const std::string& name, ros2::Reliability reliability,
                           ros2::Durability durability, int depth) {
    const dds_entity_t topic = dds_create_topic(participant_, type, name.c_str(), nullptr, nullptr);
    if (topic < 0) return topic;
    dds_qos_t* qos = ros2::ros_qos(reliability, durability, depth);
    const dds_entity_t reader = dds_create_reader(participant_, topic, qos, nullptr);
    dds_delete_qos(qos);
    return reader;
  }

  // The DDS thread: whatever arrived, taken (loaned) and queued, until the destructor.
  void run() {
    while (!quit_) {
      dds_waitset_wait(waitset_, nullptr, 0, DDS_MSECS(50));
      take(points_reader_, [this](const void* m) { on_cloud(*static_cast<const sensor_msgs_msg_dds__PointCloud2_*>(m)); });
      take(imu_reader_, [this](const void* m) { on_imu(*static_cast<const sensor_msgs_msg_dds__Imu_*>(m)); });
      take(tf_reader_, [this](const void* m) { on_tf(*static_cast<const tf2_msgs_msg_dds__TFMessage_*>(m)); });
      take(pose_reader_,
           [this](const void* m) { on_initial_pose(*static_cast<const geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(m)); });
    }
  }

  template <class F>
  static void take(dds_entity_t reader, F on_sample) {
    if (reader <= 0) return;
    constexpr int kBatch = 32;
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    for (;;) {
      const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
      if (n <= 0) return;
      for (dds_return_t i = 0; i < n; ++i)
        if (infos[i].valid_data) on_sample(samples[i]);
      dds_return_loan(reader, samples, n);
      if (n < kBatch) return;
    }
  }

  static std::string text(const char* s) { return s == nullptr ? std::string() : std::string(s); }

  void on_cloud(const sensor_msgs_msg_dds__PointCloud2_& m) {
    PackedCloud packed;
    packed.stamp = ros2::seconds(m.header.stamp);
    packed.height = m.height;
    packed.width = m.width;
    packed.point_step = m.point_step;
    packed.row_step = m.row_step;
    packed.is_bigendian = m.is_bigendian;
    for (std::uint32_t i = 0; i < m.fields._length; ++i) {
      const sensor_msgs_msg_dds__PointField_& f = m.fields._buffer[i];
      packed.fields.push_back({text(f.name), f.offset, f.datatype, f.count});
    }
    packed.data = m.data._buffer;
    packed.data_size = m.data._length;
    PointTimeOptions time;
    time.field = s_.point_time;
    time.stamp_at = s_.stamp_at;
    auto cloud = std::make_shared<PointCloud>();
    std::size_t dropped_points = 0;
    const Status s = decode_packed_cloud(packed, time, s_.points_topic, *cloud, dropped_points);
    const std::lock_guard<std::mutex> lock(mutex_);
    touch();
    ++received_scans_;
    if (lidar_frame_.empty()) lidar_frame_ = text(m.header.frame_id);
    if (!s) {  // one broken message of a live stream: dropped, not the end of the run
      if (bad_clouds_++ == 0) spdlog::warn("{} (dropped, as any more: counted)", s.message());
      return;
    }
    dropped_points_ += dropped_points;
    if (too_late(packed.stamp)) return;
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
  void on_initial_pose(const geometry_msgs_msg_dds__PoseWithCovarianceStamped_& m) {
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
    pose.covariance = Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(m.pose.covariance);
    const std::lock_guard<std::mutex> lock(mutex_);
    operator_events_.push_back(std::move(pose));
    spdlog::info("{}: an operator's pose on {}: x {:.2f} y {:.2f}", info_.description, s_.initial_pose_topic, T.translation().x(),
                 T.translation().y());
    ready_.notify_one();
  }

  void on_tf(const tf2_msgs_msg_dds__TFMessage_& m) {
    const std::lock_guard<std::mutex> lock(mutex_);
    for (std::uint32_t i = 0; i < m.transforms._length; ++i) {
      const geometry_msgs_msg_dds__TransformStamped_& t = m.transforms._buffer[i];
      Isometry3 T = Isometry3::Identity();
      const auto& r = t.transform.rotation;
      T.linear() = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
      T.translation() = Vector3(t.transform.translation.x, t.transform.translation.y, t.transform.translation.z);
      if (T.matrix().allFinite()) tf_.add(text(t.header.frame_id), text(t.child_frame_id), T);
    }
    ready_.notify_one();
  }

  // The extrinsic a robot publishes: its static transforms from the IMU's frame to the clouds'.
  void wait_for_extrinsic() {
    if (s_.tf_static_topic.empty() || s_.imu_topic == "none" || s_.extrinsic_wait <= 0.0) return;
    spdlog::info("{}: subscribed; waiting up to {:.1f} s for the first messages and the extrinsic on {}", info_.description,
                 s_.extrinsic_wait, s_.tf_static_topic);
    std::unique_lock<std::mutex> lock(mutex_);
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(s_.extrinsic_wait);
    std::optional<Isometry3> T;
    while (!(T = connected()) && std::chrono::steady_clock::now() < until && !(stop_ != nullptr && stop_->load()))
      ready_.wait_for(lock, std::chrono::milliseconds(50));
    if (T) {
      info_.T_imu_lidar = *T;
      spdlog::info("{}: extrinsic {} -> {} from {}", info_.description, imu_frame_, lidar_frame_, s_.tf_static_topic);
    } else {
      spdlog::warn(
          "{}: after {:.1f} s, {} has no transforms from the IMU's frame '{}' to the clouds' '{}': the pipeline's "
          "extrinsics are used (else identity)",
          info_.description, s_.extrinsic_wait, s_.tf_static_topic, imu_frame_, lidar_frame_);
    }
  }

  std::optional<Isometry3> connected() const {
    if (imu_frame_.empty() || lidar_frame_.empty()) return std::nullopt;
    if (imu_frame_ == lidar_frame_) return Isometry3::Identity();
    return tf_.lookup(imu_frame_, lidar_frame_);
  }

  void on_imu(const sensor_msgs_msg_dds__Imu_& m) {
    ImuSample sample;
    sample.stamp = ros2::seconds(m.header.stamp);
    sample.acc = Vector3(m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z);
    sample.gyro = Vector3(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z);
    const std::lock_guard<std::mutex> lock(mutex_);
    touch();
    if (received_imu_++ == 0) imu_frame_ = text(m.header.frame_id);
    if (!sample.acc.allFinite() || !sample.gyro.allFinite()) {
      if (bad_imu_++ == 0) spdlog::warn("{}: non-finite IMU sample dropped (and any more, counted)", s_.imu_topic);
      return;
    }
    if (too_late(sample.stamp)) return;
    if (s_.acc_unit == "auto" && !acc_decided_) {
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
      spdlog::warn(
          "{}: a message stamped {:.6f} s, out of order with what was already handed on ({:.6f} s): dropped (and "
          "any more, counted)",
          info_.description, stamp, emitted_);
    return true;
  }

  // The stream jumped back: what still waits is the old stream's, and the new one is handed on.
  void start_over(double stamp) {
    spdlog::warn(
        "{}: a message stamped {:.3f} s, {:.3f} s before what was handed on: the stream started over (a bag "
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
    dds_sample_lost_status_t lost{};
    if (points_reader_ > 0) dds_get_sample_lost_status(points_reader_, &lost);
    lost_in_queue_ = lost.total_count;
    spdlog::info(
        "{}: {}; received {} scans and {} IMU samples; {} scans lost on the way (DDS sample lost); "
        "dropped: {} scans (behind), {} late messages, {} broken clouds, {} non-finite IMU samples, {} points; "
        "{} jumps back",
        info_.description, why, received_scans_, received_imu_, lost_in_queue_, dropped_scans_, late_, bad_clouds_, bad_imu_,
        dropped_points_, jumps_);
  }

  Ros2SourceSettings s_;
  SourceInfo info_;
  const std::atomic<bool>* stop_ = nullptr;
  Isometry3 T_imu_base_ = Isometry3::Identity();
  dds_entity_t participant_ = 0, waitset_ = 0;
  dds_entity_t points_reader_ = 0, imu_reader_ = 0, tf_reader_ = 0, pose_reader_ = 0;
  std::atomic<bool> quit_{false};
  std::thread thread_;

  std::mutex mutex_;  ///< guards everything below: the DDS thread fills, next() empties
  std::condition_variable ready_;
  std::deque<Scan> scans_;
  std::deque<ImuSample> imu_;
  std::deque<AuxMeasurement> operator_events_;  ///< an operator's poses
  double latest_ = -INFINITY;                   ///< the latest stamp received
  double emitted_ = -INFINITY;                  ///< the stamp of the last event handed on
  double tail_from_ = INFINITY;                 ///< after a jump back: the old stream's tail is stamped from here
  std::chrono::steady_clock::time_point last_message_;
  bool have_data_ = false;
  double acc_scale_ = 1.0;
  bool acc_decided_ = false;
  std::vector<double> norms_;
  StaticTransforms tf_;
  std::string lidar_frame_, imu_frame_;  ///< the first messages' frame_ids
  std::uint64_t scans_out_ = 0;          ///< the index of the next scan handed on
  std::size_t received_scans_ = 0, received_imu_ = 0, lost_in_queue_ = 0;
  std::size_t dropped_scans_ = 0, late_ = 0, bad_clouds_ = 0, bad_imu_ = 0, dropped_points_ = 0, jumps_ = 0;
  bool reported_end_ = false;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Source, tether::Ros2Source, "ros2", "0.1.0",
              "subscribes to live sensor_msgs/msg/PointCloud2 and Imu as ROS 2 topics over DDS (Cyclone DDS)")
