// sink/ros1: the localization on a ROS 1 master (Debian's roscpp), for a robot's other nodes:
//  - nav_msgs/Odometry (`odometry_topic`) and geometry_msgs/PoseWithCovarianceStamped
//    (`pose_topic`): the base frame's pose in the map frame, with the window's covariance;
//  - TF: map -> base_frame, or, with `odom_frame` set, map -> odom composed with the robot's own
//    odom -> base_frame at the frame's stamp (REP 105), so that odometry keeps the robot's TF tree
//    smooth while tether corrects its drift;
//  - diagnostic_msgs/DiagnosticArray on /diagnostics: the tracking status as a level (OK on the
//    map; WARN off the map, degraded or initializing; ERROR lost or no_scans) with the position
//    sigma, the points used and the frame's compute time. A no_scans frame (the lidar silent,
//    the last frame's pose) publishes only the diagnostics: no stale pose, no TF.
// Frames: tether estimates the IMU's pose; `base_in_imu` ([x y z qx qy qz qw], the base frame's
// pose in the IMU frame) gives the base frame's. Covariance: ROS's order (x y z, then rotations
// about x y z), both in the map frame's axes: the window's covariance of the IMU pose (right
// perturbation [omega; v] in the IMU frame) moved to the base frame and rotated into the map's.
#include <tether/frame_diagnostics.hpp>
#include <tether/lie.hpp>
#include <tether/log.hpp>
#include <tether/pose_config.hpp>
#include <tether/ros_covariance.hpp>
#include <tether/settings_table.hpp>
#include <tether/sink.hpp>
#include <tether/topic_keys.hpp>

#include "ros1_init.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace tether {
namespace {

struct Ros1SinkSettings : RosPoseOutputSettings {
  Ros1SinkSettings() {
    odometry_topic = "/tether/odometry";
    pose_topic = "/tether/pose";
  }
  std::string node_name = "tether";
};

ros::Time ros_time(double stamp) {
  ros::Time t;
  t.fromSec(stamp);
  return t;
}

class Ros1Sink : public Sink {
 public:
  static const SettingsTable<Ros1SinkSettings>& settings_table() {
    using S = Ros1SinkSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("node_name", "", "the ROS node's name (the first ROS 1 module of a run names it)", &S::node_name);
      add_ros_pose_output_keys(t, RosVersion::kRos1);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    if (Status s = pose_parameter(params, "base_in_imu", s_.base_in_imu, T_imu_base_); !s) return s;
    if (Status s = ros1::init_ros(s_.node_name); !s) return s;
    nh_ = std::make_unique<ros::NodeHandle>();
    if (!s_.odometry_topic.empty()) odometry_ = nh_->advertise<nav_msgs::Odometry>(s_.odometry_topic, 10);
    if (!s_.pose_topic.empty()) pose_ = nh_->advertise<geometry_msgs::PoseWithCovarianceStamped>(s_.pose_topic, 10);
    if (s_.diagnostics) diagnostics_ = nh_->advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);
    if (s_.publish_tf) broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();
    if (s_.publish_tf && !s_.odom_frame.empty()) {
      tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
      tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, *nh_);
    }
    return Status::ok();
  }

  Status write(const FrameOutput& frame) override {
    if (frame.status == TrackingStatus::kInitializing || frame.status == TrackingStatus::kNoScans) {
      publish_diagnostics(frame);
      return Status::ok();
    }
    const Isometry3 T_map_base = frame.T_world_imu * T_imu_base_;
    const ros::Time stamp = ros_time(frame.stamp);
    geometry_msgs::PoseWithCovariance pose;
    to_pose(T_map_base, pose.pose);
    const Matrix6 C = ros_pose_covariance(frame.covariance, T_imu_base_, T_map_base);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) pose.covariance[static_cast<std::size_t>(6 * r + c)] = C(r, c);
    if (odometry_) {
      nav_msgs::Odometry m;
      m.header.stamp = stamp;
      m.header.frame_id = s_.map_frame;
      m.child_frame_id = s_.base_frame;
      m.pose = pose;
      // The twist is the child's: the IMU's velocity in the map, rotated into the base frame (the
      // lever arm's share is left out: it needs the angular rate, which the frame does not carry).
      const Vector3 v = T_map_base.linear().transpose() * frame.v_world;
      m.twist.twist.linear.x = v.x();
      m.twist.twist.linear.y = v.y();
      m.twist.twist.linear.z = v.z();
      m.twist.covariance[0] = -1.0;  // unknown
      odometry_.publish(m);
    }
    if (pose_) {
      geometry_msgs::PoseWithCovarianceStamped m;
      m.header.stamp = stamp;
      m.header.frame_id = s_.map_frame;
      m.pose = pose;
      pose_.publish(m);
    }
    if (broadcaster_) publish_tf(T_map_base, stamp);
    publish_diagnostics(frame);
    return Status::ok();
  }

 private:
  static void to_pose(const Isometry3& T, geometry_msgs::Pose& p) {
    const Eigen::Quaterniond q(T.linear());
    p.position.x = T.translation().x();
    p.position.y = T.translation().y();
    p.position.z = T.translation().z();
    p.orientation.x = q.x();
    p.orientation.y = q.y();
    p.orientation.z = q.z();
    p.orientation.w = q.w();
  }

  void publish_tf(const Isometry3& T_map_base, const ros::Time& stamp) {
    geometry_msgs::TransformStamped t;
    t.header.stamp = stamp;
    t.header.frame_id = s_.map_frame;
    Isometry3 T = T_map_base;
    t.child_frame_id = s_.base_frame;
    if (!s_.odom_frame.empty()) {
      geometry_msgs::TransformStamped odom_base;
      try {
        odom_base = tf_buffer_->lookupTransform(s_.odom_frame, s_.base_frame, stamp, ros::Duration(0.05));
      } catch (const tf2::TransformException& e) {
        if (!warned_tf_)
          spdlog::warn("sink/ros1: no {} -> {} in TF ({}): map -> {} not published", s_.odom_frame, s_.base_frame, e.what(),
                       s_.odom_frame);
        warned_tf_ = true;
        return;
      }
      const auto& r = odom_base.transform.rotation;
      const auto& p = odom_base.transform.translation;
      Isometry3 T_odom_base = Isometry3::Identity();
      T_odom_base.linear() = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
      T_odom_base.translation() = Vector3(p.x, p.y, p.z);
      T = T_map_base * T_odom_base.inverse();
      t.child_frame_id = s_.odom_frame;
    }
    const Eigen::Quaterniond q(T.linear());
    t.transform.translation.x = T.translation().x();
    t.transform.translation.y = T.translation().y();
    t.transform.translation.z = T.translation().z();
    t.transform.rotation.x = q.x();
    t.transform.rotation.y = q.y();
    t.transform.rotation.z = q.z();
    t.transform.rotation.w = q.w();
    broadcaster_->sendTransform(t);
  }

  void publish_diagnostics(const FrameOutput& frame) {
    if (!diagnostics_) return;
    diagnostic_msgs::DiagnosticArray array;
    array.header.stamp = ros_time(frame.stamp);
    diagnostic_msgs::DiagnosticStatus status;
    status.name = "tether: localization";
    status.hardware_id = s_.node_name;
    status.level = diagnostic_level(frame.status);  // diagnostic_msgs' OK, WARN, ERROR
    status.message = to_string(frame.status);
    for (const auto& [key, value] : diagnostic_values(frame)) {
      diagnostic_msgs::KeyValue kv;
      kv.key = key;
      kv.value = value;
      status.values.push_back(kv);
    }
    array.status.push_back(status);
    diagnostics_.publish(array);
  }

  Ros1SinkSettings s_;
  Isometry3 T_imu_base_ = Isometry3::Identity();
  std::unique_ptr<ros::NodeHandle> nh_;
  ros::Publisher odometry_, pose_, diagnostics_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> broadcaster_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  bool warned_tf_ = false;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Sink, tether::Ros1Sink, "ros1", "0.1.0",
              "publishes poses with covariance, TF and diagnostics on a ROS 1 master")
