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
#include <tether/live_queue.hpp>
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
#include <memory>
#include <string>

namespace tether {
namespace {

struct Ros1SourceSettings : LiveTopicSettings {
  Ros1SourceSettings() { points_queue = 4; }
  std::string node_name = "tether";
  std::string relocalize_service = "relocalize";  ///< in the node's namespace: /<node_name>/relocalize
};

double seconds(const ros::Time& t) { return static_cast<double>(t.sec) + 1e-9 * static_cast<double>(t.nsec); }

class Ros1Source : public Source {
 public:
  static const SettingsTable<Ros1SourceSettings>& settings_table() {
    using S = Ros1SourceSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("node_name", "", "the ROS node's name (the first ROS 1 module of a run names it)", &S::node_name);
      add_live_topic_keys(t, RosVersion::kRos1);
      t.add("relocalize_service", "",
            "std_srvs/Trigger service, in the node's namespace, that asks for a re-localization on the whole map "
            "(needs a `global:` localizer; \"\": none)",
            &S::relocalize_service);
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
    LiveQueueOptions options;
    if (Status s = pose_parameter(params, "base_in_imu", s_.base_in_imu, options.T_imu_base); !s) return s;
    if (Status s = ros1::init_ros(s_.node_name); !s) return s;
    info_.description = "ros1 " + ros::master::getURI() + " (scans on " + s_.points_topic +
                        (s_.has_imu() ? ", IMU on " + s_.imu_topic : ", no IMU") + ")";
    options.description = info_.description;
    options.stop = context.stop;
    options.alive = [] { return ros::ok(); };
    options.lost_messages = [this] { return lost_in_queue_.load(); };
    options.lost_how = "lost in the subscriber queue (header.seq gaps)";
    queue_.emplace(s_, std::move(options));

    nh_ = std::make_unique<ros::NodeHandle>();
    ros::SubscribeOptions points;
    points.init<sensor_msgs::PointCloud2>(s_.points_topic, static_cast<std::uint32_t>(s_.points_queue),
                                          [this](const sensor_msgs::PointCloud2ConstPtr& m) { on_cloud(*m); });
    points.callback_queue = &callbacks_;
    points.transport_hints = ros::TransportHints().tcpNoDelay();
    points_sub_ = nh_->subscribe(points);
    if (s_.has_imu()) {
      ros::SubscribeOptions imu;
      imu.init<sensor_msgs::Imu>(s_.imu_topic, static_cast<std::uint32_t>(s_.imu_queue),
                                 [this](const sensor_msgs::ImuConstPtr& m) { on_imu(*m); });
      imu.callback_queue = &callbacks_;
      imu.transport_hints = ros::TransportHints().tcpNoDelay();
      imu_sub_ = nh_->subscribe(imu);
    }
    if (!s_.tf_static_topic.empty()) {
      ros::SubscribeOptions tf;
      tf.init<tf2_msgs::TFMessage>(s_.tf_static_topic, 100, [this](const tf2_msgs::TFMessageConstPtr& m) { on_tf(*m); });
      tf.callback_queue = &callbacks_;
      tf_sub_ = nh_->subscribe(tf);
    }
    if (!s_.initial_pose_topic.empty()) {
      ros::SubscribeOptions pose;
      pose.init<geometry_msgs::PoseWithCovarianceStamped>(
          s_.initial_pose_topic, 10, [this](const geometry_msgs::PoseWithCovarianceStampedConstPtr& m) { on_initial_pose(*m); });
      pose.callback_queue = &callbacks_;
      pose_sub_ = nh_->subscribe(pose);
    }
    if (!s_.relocalize_service.empty()) {
      ros::AdvertiseServiceOptions service;
      service.init<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
          s_.relocalize_service,
          [this](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) { return on_relocalize(response); });
      service.callback_queue = &callbacks_;
      private_nh_ = std::make_unique<ros::NodeHandle>("~");
      relocalize_srv_ = private_nh_->advertiseService(service);
    }
    spinner_ = std::make_unique<ros::AsyncSpinner>(1, &callbacks_);
    spinner_->start();
    if (const std::optional<Isometry3> T = queue_->wait_for_extrinsic()) info_.T_imu_lidar = *T;
    return Status::ok();
  }

  SourceInfo info() const override { return info_; }

  Status next(Event& event) override { return queue_->next(event); }

 private:
  void on_cloud(const sensor_msgs::PointCloud2& m) {
    // roscpp drops what overflows a subscriber's queue before any callback sees it; the header's
    // sequence numbers tell how many (publishers number their messages). One spinner thread calls.
    if (received_clouds_++ > 0 && m.header.seq > last_seq_ + 1) lost_in_queue_ += m.header.seq - last_seq_ - 1;
    last_seq_ = m.header.seq;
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
    queue_->add_cloud(packed, m.header.frame_id);
  }

  void on_initial_pose(const geometry_msgs::PoseWithCovarianceStamped& m) {
    const auto& p = m.pose.pose;
    queue_->add_operator_pose(
        ros_pose(p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w),
        Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(m.pose.covariance.data()));
  }

  // The service only hands the request on: whether the session can re-localize, it says in its log.
  bool on_relocalize(std_srvs::Trigger::Response& response) {
    queue_->add_relocalize_request(relocalize_srv_.getService());
    response.success = true;
    response.message = "re-localization requested: searched at the next frame (needs a `global:` localizer)";
    return true;
  }

  void on_tf(const tf2_msgs::TFMessage& m) {
    for (const geometry_msgs::TransformStamped& t : m.transforms) {
      const auto& p = t.transform.translation;
      const auto& r = t.transform.rotation;
      queue_->add_static_transform(t.header.frame_id, t.child_frame_id, ros_pose(p.x, p.y, p.z, r.x, r.y, r.z, r.w));
    }
  }

  void on_imu(const sensor_msgs::Imu& m) {
    ImuSample sample;
    sample.stamp = seconds(m.header.stamp);
    sample.acc = Vector3(m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z);
    sample.gyro = Vector3(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z);
    queue_->add_imu(sample, m.header.frame_id);
  }

  Ros1SourceSettings s_;
  SourceInfo info_;
  std::optional<LiveEventQueue> queue_;
  std::unique_ptr<ros::NodeHandle> nh_, private_nh_;
  ros::CallbackQueue callbacks_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::Subscriber points_sub_, imu_sub_, tf_sub_, pose_sub_;
  ros::ServiceServer relocalize_srv_;
  std::size_t received_clouds_ = 0;  ///< the spinner thread's
  std::uint32_t last_seq_ = 0;       ///< the spinner thread's
  std::atomic<std::size_t> lost_in_queue_{0};
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Source, tether::Ros1Source, "ros1", "0.1.0",
              "subscribes to live sensor_msgs/PointCloud2 and Imu on a ROS 1 master")
