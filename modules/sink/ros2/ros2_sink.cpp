// sink/ros2: the localization on ROS 2 topics, spoken through Cyclone DDS as a ROS 2 node's rmw
// (rmw_cyclonedds, Humble/Jazzy) would: no ROS 2 installation needed (ros2_common/ros2_dds.hpp).
// The same semantics as sink/ros1:
//  - nav_msgs/msg/Odometry (`odometry_topic`) and geometry_msgs/msg/PoseWithCovarianceStamped
//    (`pose_topic`): the base frame's pose in the map frame, with the window's covariance;
//  - tf2_msgs/msg/TFMessage on /tf: map -> base_frame, or, with `odom_frame` set, map -> odom
//    composed with the robot's own odom -> base_frame from /tf at the frame's stamp (REP 105);
//  - diagnostic_msgs/msg/DiagnosticArray on /diagnostics: the tracking status as a level (OK on
//    the map; WARN off the map, degraded or initializing; ERROR lost or no_scans) with the position
//    sigma, the points used and the frame's compute time. A no_scans frame publishes only that.
// QoS: ROS 2's default profile (reliable, keep last `depth`, volatile) for the poses and the
// diagnostics; /tf as tf2_ros's TransformBroadcaster (reliable, keep last 100). `durability:
// transient_local` lets a subscriber that comes late get the last `depth` messages.
// Frames: `base_in_imu` ([x y z qx qy qz qw]) is the base frame's pose in the IMU frame.
// Covariance: ROS's order (x y z, then rotations about x y z), in the map frame's axes: the
// window's covariance of the IMU pose (right perturbation [omega; v] in the IMU frame) moved to
// the base frame and rotated into the map's, then its blocks swapped.
#include <tether/frame_diagnostics.hpp>
#include <tether/lie.hpp>
#include <tether/log.hpp>
#include <tether/pose_config.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/ros_covariance.hpp>
#include <tether/settings_table.hpp>
#include <tether/sink.hpp>
#include <tether/topic_keys.hpp>

#include <ros2_dds.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <string>
#include <thread>
#include <vector>

namespace tether {
namespace {

struct Ros2SinkSettings : ros2::NodeSettings, RosPoseOutputSettings {
  int depth = 10;  ///< keep last, the poses and diagnostics
  std::string durability = "volatile";
  int wait_for_subscribers = 0;  ///< before the first message: until each topic has this many
  double wait_timeout = 10.0;    ///< [s]
  double flush_timeout = 2.0;    ///< [s] at the end: for the subscribers to acknowledge
  double tf_tolerance = 0.1;     ///< [s] odom -> base this far past the newest is the newest
};

geometry_msgs_msg_dds__Pose_ to_pose(const Isometry3& T) {
  const Eigen::Quaterniond q(T.linear());
  geometry_msgs_msg_dds__Pose_ p{};
  p.position = {T.translation().x(), T.translation().y(), T.translation().z()};
  p.orientation = {q.x(), q.y(), q.z(), q.w()};
  return p;
}

/// A stamped pose, as the robot's odom -> base arrives on /tf.
struct StampedPose {
  double stamp = 0.0;
  Isometry3 T = Isometry3::Identity();
};

class Ros2Sink : public Sink {
 public:
  static const SettingsTable<Ros2SinkSettings>& settings_table() {
    using S = Ros2SinkSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      ros2::add_node_keys(t, ", the diagnostics' hardware_id");
      add_ros_pose_output_keys(t, RosVersion::kRos2);
      t.add("depth", "", "QoS history: keep the last this many (poses, diagnostics)", &S::depth).range(1, 100000);
      t.add_enum("durability", std::vector<std::string>{"volatile", "transient_local"},
                 "QoS durability of the poses and diagnostics (ROS 2's default: volatile)", &S::durability);
      t.add("wait_for_subscribers", "",
            "before the first message, wait until every topic has this many subscribers (and, with odom_frame, odom -> "
            "base_frame is on /tf)",
            &S::wait_for_subscribers)
          .range(0, 1000);
      t.add("wait_timeout", "s", "how long to wait for them (then publish anyway)", &S::wait_timeout).range(0.0, 3600.0);
      t.add("flush_timeout", "s", "at the end, how long to wait for subscribers to acknowledge", &S::flush_timeout)
          .range(0.0, 60.0);
      t.add("tf_tolerance", "s", "odom -> base_frame this far past the newest on /tf is taken as the newest", &S::tf_tolerance)
          .range(0.0, 10.0);
      return t;
    }();
    return table;
  }

  ~Ros2Sink() override {
    if (participant_ > 0) dds_delete(participant_);
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    if (Status s = pose_parameter(params, "base_in_imu", s_.base_in_imu, T_imu_base_); !s) return s;
    const auto invalid = [&](const std::string& key, const std::string& why) {
      return Status::error(Status::Code::kInvalidArgument, params[key].location().to_string() + ": " + why);
    };
    std::string odometry_name, pose_name;
    if (!s_.odometry_topic.empty() && (odometry_name = ros2::dds_topic_name(s_.odometry_topic)).empty())
      return invalid("odometry_topic", "'" + s_.odometry_topic + "' is not a ROS 2 topic name");
    if (!s_.pose_topic.empty() && (pose_name = ros2::dds_topic_name(s_.pose_topic)).empty())
      return invalid("pose_topic", "'" + s_.pose_topic + "' is not a ROS 2 topic name");
    if (s_.publish_tf && s_.odom_frame == s_.base_frame)
      return invalid("odom_frame", "is the base frame '" + s_.base_frame + "'");
    int domain = 0;
    if (Status s = ros2::create_node_participant(s_, params, "sink/ros2", participant_, domain); !s) return s;
    const ros2::Durability durability =
        s_.durability == "transient_local" ? ros2::Durability::kTransientLocal : ros2::Durability::kVolatile;
    if (!odometry_name.empty()) odometry_ = make_writer(&nav_msgs_msg_dds__Odometry__desc, odometry_name, durability, s_.depth);
    if (!pose_name.empty())
      pose_ = make_writer(&geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, pose_name, durability, s_.depth);
    if (s_.publish_tf) tf_ = make_writer(&tf2_msgs_msg_dds__TFMessage__desc, "rt/tf", ros2::Durability::kVolatile, 100);
    if (s_.diagnostics)
      diagnostics_ = make_writer(&diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics", durability, s_.depth);
    if (s_.publish_tf && !s_.odom_frame.empty()) {
      // The robot's odometry on /tf, as tf2_ros's TransformListener subscribes to it.
      dds_qos_t* qos = ros2::endpoint_qos(&tf2_msgs_msg_dds__TFMessage__desc, s_.distro(), ros2::Reliability::kReliable,
                                          ros2::Durability::kVolatile, 100);
      dds_qset_ignorelocal(qos, DDS_IGNORELOCAL_PARTICIPANT);  // not our own map -> odom
      const dds_entity_t topic = dds_create_topic(participant_, &tf2_msgs_msg_dds__TFMessage__desc, "rt/tf", nullptr, nullptr);
      tf_reader_ = topic < 0 ? topic : dds_create_reader(participant_, topic, qos, nullptr);
      dds_delete_qos(qos);
    }
    for (const dds_entity_t e : {odometry_, pose_, tf_, diagnostics_, tf_reader_})
      if (e < 0)
        return Status::error(Status::Code::kIoError,
                             std::string("sink/ros2: a DDS topic could not be made: ") + dds_strretcode(e));
    const dds_entity_t graph =
        ros2::announce_node(participant_, s_.node_name, {tf_reader_}, {odometry_, pose_, tf_, diagnostics_}, s_.distro());
    if (graph < 0) spdlog::warn("sink/ros2: the node is not on the ROS 2 graph: {}", dds_strretcode(graph));
    return Status::ok();
  }

  Status write(const FrameOutput& frame) override {
    if (!waited_) wait_for_subscribers();
    if (frame.status == TrackingStatus::kInitializing || frame.status == TrackingStatus::kNoScans) {
      publish_diagnostics(frame);
      return Status::ok();
    }
    const Isometry3 T_map_base = frame.T_world_imu * T_imu_base_;
    const builtin_interfaces_msg_dds__Time_ stamp = ros2::ros_time(frame.stamp);
    geometry_msgs_msg_dds__PoseWithCovariance_ pose{};
    pose.pose = to_pose(T_map_base);
    const Matrix6 C = ros_pose_covariance(frame.covariance, T_imu_base_, T_map_base);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) pose.covariance[6 * r + c] = C(r, c);
    if (odometry_ > 0) {
      nav_msgs_msg_dds__Odometry_ m{};
      m.header = {stamp, ros2::c_str(s_.map_frame)};
      m.child_frame_id = ros2::c_str(s_.base_frame);
      m.pose = pose;
      // The twist is the child's: the IMU's velocity in the map, rotated into the base frame (the
      // lever arm's share is left out: it needs the angular rate, which the frame does not carry).
      const Vector3 v = T_map_base.linear().transpose() * frame.v_world;
      m.twist.twist.linear = {v.x(), v.y(), v.z()};
      m.twist.covariance[0] = -1.0;  // unknown
      if (Status s = write_sample(odometry_, &m, "odometry_topic"); !s) return s;
    }
    if (pose_ > 0) {
      geometry_msgs_msg_dds__PoseWithCovarianceStamped_ m{};
      m.header = {stamp, ros2::c_str(s_.map_frame)};
      m.pose = pose;
      if (Status s = write_sample(pose_, &m, "pose_topic"); !s) return s;
    }
    if (tf_ > 0) publish_tf(T_map_base, frame.stamp);
    publish_diagnostics(frame);
    return Status::ok();
  }

  Status finish() override {
    // Reliable subscribers get what was written before the participant goes (its deletion
    // drops whatever is not acknowledged).
    const dds_duration_t timeout = static_cast<dds_duration_t>(s_.flush_timeout * 1e9);
    for (const dds_entity_t w : {odometry_, pose_, tf_, diagnostics_})
      if (w > 0 && dds_wait_for_acks(w, timeout) == DDS_RETCODE_TIMEOUT)
        spdlog::warn("sink/ros2: a subscriber did not acknowledge everything within {} s", s_.flush_timeout);
    if (participant_ > 0) dds_delete(participant_);
    participant_ = 0;
    return Status::ok();
  }

 private:
  dds_entity_t make_writer(const dds_topic_descriptor_t* type, const std::string& name, ros2::Durability durability, int depth) {
    const dds_entity_t topic = dds_create_topic(participant_, type, name.c_str(), nullptr, nullptr);
    if (topic < 0) return topic;
    dds_qos_t* qos = ros2::endpoint_qos(type, s_.distro(), ros2::Reliability::kReliable, durability, depth);
    const dds_entity_t writer = dds_create_writer(participant_, topic, qos, nullptr);
    dds_delete_qos(qos);
    return writer;
  }

  Status write_sample(dds_entity_t writer, const void* sample, const char* what) {
    const dds_return_t rc = dds_write(writer, sample);
    if (rc == DDS_RETCODE_OK) return Status::ok();
    if (rc == DDS_RETCODE_TIMEOUT) {  // a reliable subscriber too slow: the frame is not worth stopping for
      if (!warned_slow_) spdlog::warn("sink/ros2: {}: a subscriber is too slow, a message was dropped", what);
      warned_slow_ = true;
      return Status::ok();
    }
    return Status::error(Status::Code::kIoError, std::string("sink/ros2: ") + what + ": " + dds_strretcode(rc));
  }

  // Until every topic has `wait_for_subscribers` matched subscribers (and, for map -> odom, the
  // robot's odom -> base has come on /tf) or `wait_timeout` passed.
  void wait_for_subscribers() {
    waited_ = true;
    if (s_.wait_for_subscribers <= 0) return;
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(s_.wait_timeout);
    for (;;) {
      bool all = true;
      for (const dds_entity_t w : {odometry_, pose_, tf_, diagnostics_}) {
        if (w <= 0) continue;
        dds_publication_matched_status_t status{};
        dds_get_publication_matched_status(w, &status);
        if (status.current_count < static_cast<std::uint32_t>(s_.wait_for_subscribers)) all = false;
      }
      if (tf_reader_ > 0) {  // and, for map -> odom, the robot's odometry
        take_odometry();
        if (odom_base_.empty()) all = false;
      }
      if (all) return;
      if (std::chrono::steady_clock::now() >= until) {
        spdlog::warn("sink/ros2: not {} subscriber(s) on every topic after {} s: publishing anyway", s_.wait_for_subscribers,
                     s_.wait_timeout);
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  // The robot's odom -> base_frame messages that arrived on /tf since the last frame.
  void take_odometry() {
    void* samples[16] = {};
    dds_sample_info_t infos[16];
    for (;;) {
      const dds_return_t n = dds_take(tf_reader_, samples, infos, 16, 16);
      if (n <= 0) break;
      for (dds_return_t i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const auto* m = static_cast<const tf2_msgs_msg_dds__TFMessage_*>(samples[i]);
        for (std::uint32_t k = 0; k < m->transforms._length; ++k) {
          const geometry_msgs_msg_dds__TransformStamped_& t = m->transforms._buffer[k];
          if (t.header.frame_id == nullptr || t.child_frame_id == nullptr || s_.odom_frame != t.header.frame_id ||
              s_.base_frame != t.child_frame_id)
            continue;
          const double stamp = ros2::seconds(t.header.stamp);
          if (!odom_base_.empty() && stamp <= odom_base_.back().stamp) {
            if (stamp < odom_base_.back().stamp - 1.0)
              odom_base_.clear();  // the robot's clock went back
            else
              continue;
          }
          const auto& p = t.transform.translation;
          const auto& r = t.transform.rotation;
          odom_base_.push_back({stamp, ros_pose(p.x, p.y, p.z, r.x, r.y, r.z, r.w)});
        }
      }
      dds_return_loan(tf_reader_, samples, n);
    }
    while (odom_base_.size() > 2 && odom_base_.front().stamp < odom_base_.back().stamp - 10.0) odom_base_.pop_front();
  }

  // odom -> base at `stamp`: interpolated between the messages around it (tf2's lookup), the
  // newest up to tf_tolerance after it; false when /tf has nothing that covers `stamp`.
  bool odom_base_at(double stamp, Isometry3& T) const {
    if (odom_base_.empty()) return false;
    if (stamp >= odom_base_.back().stamp) {
      if (stamp - odom_base_.back().stamp > s_.tf_tolerance) return false;
      T = odom_base_.back().T;
      return true;
    }
    if (stamp < odom_base_.front().stamp) return false;
    const auto after =
        std::upper_bound(odom_base_.begin(), odom_base_.end(), stamp, [](double t, const StampedPose& p) { return t < p.stamp; });
    const StampedPose& b = *after;
    const StampedPose& a = *(after - 1);
    const double u = (stamp - a.stamp) / (b.stamp - a.stamp);
    const Eigen::Quaterniond qa(a.T.linear()), qb(b.T.linear());
    T = Isometry3::Identity();
    T.linear() = qa.slerp(u, qb).toRotationMatrix();
    T.translation() = (1.0 - u) * a.T.translation() + u * b.T.translation();
    return true;
  }

  void publish_tf(const Isometry3& T_map_base, double stamp) {
    Isometry3 T = T_map_base;
    std::string child = s_.base_frame;
    if (!s_.odom_frame.empty()) {
      take_odometry();
      Isometry3 T_odom_base;
      if (!odom_base_at(stamp, T_odom_base)) {
        if (!warned_tf_)
          spdlog::warn("sink/ros2: no {} -> {} on /tf at {:.3f} s: map -> {} not published", s_.odom_frame, s_.base_frame, stamp,
                       s_.odom_frame);
        warned_tf_ = true;
        return;
      }
      T = T_map_base * T_odom_base.inverse();
      child = s_.odom_frame;
    }
    geometry_msgs_msg_dds__TransformStamped_ t{};
    t.header = {ros2::ros_time(stamp), ros2::c_str(s_.map_frame)};
    t.child_frame_id = ros2::c_str(child);
    const geometry_msgs_msg_dds__Pose_ p = to_pose(T);
    t.transform.translation = {p.position.x, p.position.y, p.position.z};
    t.transform.rotation = p.orientation;
    tf2_msgs_msg_dds__TFMessage_ m{};
    m.transforms._length = m.transforms._maximum = 1;
    m.transforms._buffer = &t;
    m.transforms._release = false;
    write_sample(tf_, &m, "/tf");
  }

  void publish_diagnostics(const FrameOutput& frame) {
    if (diagnostics_ <= 0) return;
    const std::string status = to_string(frame.status);
    const std::vector<std::pair<std::string, std::string>> values = diagnostic_values(frame);
    std::vector<diagnostic_msgs_msg_dds__KeyValue_> kv;
    for (const auto& [key, value] : values) kv.push_back({ros2::c_str(key), ros2::c_str(value)});
    static const std::string kName = "tether: localization";
    diagnostic_msgs_msg_dds__DiagnosticStatus_ st{};
    st.level = diagnostic_level(frame.status);
    st.name = ros2::c_str(kName);
    st.message = ros2::c_str(status);
    st.hardware_id = ros2::c_str(s_.node_name);
    const auto n = static_cast<std::uint32_t>(kv.size());
    st.values = {n, n, kv.data(), false};
    diagnostic_msgs_msg_dds__DiagnosticArray_ array{};
    static const std::string kNoFrame;
    array.header = {ros2::ros_time(frame.stamp), ros2::c_str(kNoFrame)};
    array.status = {1, 1, &st, false};
    write_sample(diagnostics_, &array, "/diagnostics");
  }

  Ros2SinkSettings s_;
  Isometry3 T_imu_base_ = Isometry3::Identity();
  dds_entity_t participant_ = 0;
  dds_entity_t odometry_ = 0, pose_ = 0, tf_ = 0, diagnostics_ = 0, tf_reader_ = 0;
  std::deque<StampedPose> odom_base_;
  bool waited_ = false;
  bool warned_tf_ = false;
  bool warned_slow_ = false;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Sink, tether::Ros2Sink, "ros2", "0.1.0",
              "publishes poses with covariance, TF and diagnostics as ROS 2 topics over DDS (Cyclone DDS)")
