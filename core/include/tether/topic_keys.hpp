// The parameters that the modules reading and writing ROS topics share (ROS 1 and ROS 2 bags,
// the sinks that publish the localization): declared once, with the message types named as each ROS version names them. A
// module's settings struct derives from the struct here and adds its own keys around add_*_keys():
//
//   struct MySettings : RecordedTopicSettings { std::string path; };
//   SettingsTable<MySettings> t;
//   t.add_input_path("path", "the bag", &MySettings::path).required();
//   add_recorded_topic_keys(t, RosVersion::kRos2);
#pragma once

#include <tether/settings_table.hpp>

#include <string>
#include <type_traits>
#include <vector>

namespace tether {

enum class RosVersion { kRos1, kRos2 };

/// A message type as the version names it: sensor_msgs/PointCloud2 (ROS 1) or
/// sensor_msgs/msg/PointCloud2 (ROS 2).
inline std::string ros_type(RosVersion ros, const std::string& package, const std::string& name) {
  return package + (ros == RosVersion::kRos2 ? "/msg/" : "/") + name;
}

/// How a source reads a recording's topics.
struct RecordedTopicSettings {
  std::string points_topic;                    ///< "" = the recording's only PointCloud2 topic
  std::string imu_topic;                       ///< "" = the recording's only Imu topic; "none" = no IMU
  std::string reference_topic;                 ///< "" = none
  std::string reference_frame;                 ///< the child frame of a TFMessage reference
  std::string tf_static_topic = "/tf_static";  ///< "" = none
  double start = 0.0;                          ///< [s] after the recording's first message
  double duration = 0.0;                       ///< [s]; 0 = to the end
  std::string point_time = "auto";             ///< auto | none | a field name
  std::string stamp_at = "auto";               ///< auto | start | end: what the header stamp marks in the sweep
  std::string acc_unit = "auto";               ///< auto | m/s2 | g
  double reorder_window = 0.5;                 ///< [s] of header time
};

/// Declares RecordedTopicSettings's keys in the table of a struct derived from it.
template <class S>
void add_recorded_topic_keys(SettingsTable<S>& t, RosVersion ros) {
  static_assert(std::is_base_of_v<RecordedTopicSettings, S>, "the settings must derive from RecordedTopicSettings");
  using R = RecordedTopicSettings;
  const std::string tf = ros_type(ros, "tf2_msgs", "TFMessage");
  t.add("points_topic", "", ros_type(ros, "sensor_msgs", "PointCloud2") + " topic (\"\": the recording's only one)",
        &R::points_topic);
  t.add("imu_topic", "", ros_type(ros, "sensor_msgs", "Imu") + " topic (\"\": the recording's only one; none: no IMU)",
        &R::imu_topic);
  t.add("reference_topic", "",
        "optional " + ros_type(ros, "nav_msgs", "Odometry") + ", " + ros_type(ros, "geometry_msgs", "PoseStamped") + " or " + tf +
            " (/tf) topic: the reference pose in the world",
        &R::reference_topic);
  t.add("reference_frame", "", "with a " + tf + " reference_topic: the child frame whose pose is the reference (base_link, say)",
        &R::reference_frame);
  t.add("tf_static_topic", "", tf + " topic whose transforms give the IMU-to-lidar extrinsic (\"\": none)", &R::tf_static_topic);
  t.add("start", "s", "skip this much after the recording's first message", &R::start).at_least(0.0);
  t.add("duration", "s", "read this much from `start` (0: to the end)", &R::duration).at_least(0.0);
  t.add("point_time", "", "per-point time field: auto (t, time, offset_time, timestamp, time_offset), none, or a field name",
        &R::point_time);
  t.add_enum("stamp_at", {"auto", "start", "end"},
             "what a cloud's header stamp marks when its time field is relative: the sweep's start (auto) or end "
             "(the ROS 1 Velodyne driver)",
             &R::stamp_at);
  t.add_enum("acc_unit", {"auto", "m/s2", "g"}, "accelerometer unit; auto: g when the first samples' magnitude is about 1",
             &R::acc_unit);
  t.add("reorder_window", "s", "how far header stamps may run out of order between topics", &R::reorder_window).range(0.0, 60.0);
}

/// What a recorder writes: the topics, their frames and the scans' point layout.
struct RecorderTopicSettings {
  std::string points_topic = "/points";
  std::string imu_topic = "/imu";
  std::string reference_topic = "/reference";
  std::string tf_static_topic = "/tf_static";
  std::string lidar_frame = "lidar";
  std::string imu_frame = "imu";
  std::string world_frame = "map";
  std::string point_layout = "compact";  ///< compact | ouster | velodyne
};

/// Declares RecorderTopicSettings's keys in the table of a struct derived from it.
template <class S>
void add_recorder_topic_keys(SettingsTable<S>& t, RosVersion ros) {
  static_assert(std::is_base_of_v<RecorderTopicSettings, S>, "the settings must derive from RecorderTopicSettings");
  using R = RecorderTopicSettings;
  t.add("points_topic", "", ros_type(ros, "sensor_msgs", "PointCloud2") + " topic of the scans", &R::points_topic);
  t.add("imu_topic", "", ros_type(ros, "sensor_msgs", "Imu") + " topic", &R::imu_topic);
  t.add("reference_topic", "", ros_type(ros, "nav_msgs", "Odometry") + " topic of the reference poses", &R::reference_topic);
  t.add("tf_static_topic", "", ros_type(ros, "tf2_msgs", "TFMessage") + " topic of the extrinsic (\"\": none)",
        &R::tf_static_topic);
  t.add("lidar_frame", "", "frame_id of the scans", &R::lidar_frame);
  t.add("imu_frame", "", "frame_id of the IMU samples, child_frame_id of the reference", &R::imu_frame);
  t.add("world_frame", "", "frame_id of the reference poses", &R::world_frame);
  t.add_enum("point_layout", {"compact", "ouster", "velodyne"},
             "the scans' point fields: compact (tether's, exact), or the ROS Ouster or Velodyne driver's", &R::point_layout);
}

/// How a sink publishes the localization on ROS topics (ROS 1 and ROS 2 alike).
struct RosPoseOutputSettings {
  std::string odometry_topic = "/odom";
  std::string pose_topic = "/pose";
  std::string map_frame = "map";
  std::string base_frame = "base_link";
  std::string odom_frame;  ///< "": TF map -> base_frame
  bool publish_tf = true;
  bool diagnostics = true;
  std::vector<double> base_in_imu = {0, 0, 0, 0, 0, 0, 1};
};

/// Declares RosPoseOutputSettings's keys in the table of a struct derived from it.
template <class S>
void add_ros_pose_output_keys(SettingsTable<S>& t, RosVersion ros) {
  static_assert(std::is_base_of_v<RosPoseOutputSettings, S>, "the settings must derive from RosPoseOutputSettings");
  using R = RosPoseOutputSettings;
  t.add("odometry_topic", "", ros_type(ros, "nav_msgs", "Odometry") + " topic (\"\": none)", &R::odometry_topic);
  t.add("pose_topic", "", ros_type(ros, "geometry_msgs", "PoseWithCovarianceStamped") + " topic (\"\": none)", &R::pose_topic);
  t.add("map_frame", "", "the map's frame_id", &R::map_frame);
  t.add("base_frame", "", "the robot's frame_id whose pose is published", &R::base_frame);
  t.add("odom_frame", "", "with the robot's odom -> base_frame on /tf: publish map -> odom (\"\": map -> base)", &R::odom_frame);
  t.add("publish_tf", "", "publish the transform on /tf", &R::publish_tf);
  t.add("diagnostics", "", "publish the status on /diagnostics", &R::diagnostics);
  t.add("base_in_imu", "m", "the base frame's pose in the IMU frame: [x y z qx qy qz qw] or [x y z roll pitch yaw]",
        &R::base_in_imu);
}

}  // namespace tether
