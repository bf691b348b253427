// recorder/rosbag: writes an event stream as a ROS 1 bag (format 2.0, uncompressed, bz2 or lz4
// chunks) through Debian's rosbag_storage, in the layout source/rosbag reads back:
//  - scans: sensor_msgs/PointCloud2, one row, in `point_layout`: compact (x y z float32, then
//    `time` float32 seconds from the header stamp, `intensity` float32 and `ring` uint16 when the
//    scan has them: tether's clouds without rounding), or the ROS Ouster or Velodyne driver's
//    point (see tether/point_fields.hpp);
//  - IMU: sensor_msgs/Imu, no orientation (its covariance[0] is -1, as REP 145 asks);
//  - reference poses: nav_msgs/Odometry, the IMU frame's pose in the world frame;
//  - the extrinsic: tf2_msgs/TFMessage on /tf_static, imu_frame -> lidar_frame, at the first stamp.
// Each message is recorded at its header stamp. ROS time has whole nanoseconds, so a stamp comes
// back rounded to the nearest one (exactly, for a stamp made by stamp_from_ns, as the simulator's
// are); rotations are written as tum_quaternion writes them, so that they come back bit for bit.
#include <tether/dataset_writer.hpp>
#include <tether/log.hpp>
#include <tether/point_fields.hpp>
#include <tether/recorder.hpp>
#include <tether/settings_table.hpp>
#include <tether/topic_keys.hpp>

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>

namespace tether {
namespace {

/// Parameters of recorder/rosbag: the bag, and what it writes (tether/topic_keys.hpp).
struct RosbagRecorderSettings : RecorderTopicSettings {
  std::string path;
  std::string compression = "lz4";
};

class RosbagRecorder : public Recorder {
 public:
  static const SettingsTable<RosbagRecorderSettings>& settings_table() {
    using S = RosbagRecorderSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add_output_path("path", "the bag file to write (.bag)", &S::path).required();
      t.add_enum("compression", {"none", "bz2", "lz4"}, "chunk compression", &S::compression);
      add_recorder_topic_keys(t, RosVersion::kRos1);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    layout_ = *point_layout_named(s_.point_layout);  // one of the table's choices
    return Status::ok();
  }

  Status open(const RecordingMetadata& metadata) override {
    metadata_ = metadata;
    std::error_code ec;
    const std::filesystem::path parent = std::filesystem::path(s_.path).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    try {
      bag_.open(s_.path, rosbag::bagmode::Write);
      bag_.setCompression(s_.compression == "bz2"   ? rosbag::compression::BZ2
                          : s_.compression == "lz4" ? rosbag::compression::LZ4
                                                    : rosbag::compression::Uncompressed);
    } catch (const rosbag::BagException& e) {
      return Status::error(Status::Code::kIoError, s_.path + ": cannot write: " + e.what());
    }
    open_ = true;
    return Status::ok();
  }

  Status write(const Event& event) override {
    if (!open_) return Status::error(Status::Code::kInvalidArgument, s_.path + ": write() before open()");
    const double stamp = stamp_of(event);
    if (!(stamp >= 0.0) || stamp > 4294967295.0)
      return Status::error(Status::Code::kInvalidArgument,
                           s_.path + ": stamp " + std::to_string(stamp) + " s is outside ROS time (0 .. 2^32 s)");
    const ros::Time time = ros_time(stamp);
    // rosbag refuses records at time zero (ros::TIME_MIN is 1 ns); the header keeps the true stamp.
    const ros::Time record_time = time < ros::TIME_MIN ? ros::TIME_MIN : time;
    try {
      if (!wrote_extrinsic_ && !s_.tf_static_topic.empty()) {
        bag_.write(s_.tf_static_topic, record_time, extrinsic_message(time));
        wrote_extrinsic_ = true;
      }
      if (const auto* scan = std::get_if<Scan>(&event)) {
        sensor_msgs::PointCloud2 msg;
        if (Status s = cloud_message(*scan->cloud, time, msg); !s) return s;
        bag_.write(s_.points_topic, record_time, msg);
        ++counts_.scans;
        counts_.points += scan->cloud->size();
      } else if (const auto* imu = std::get_if<ImuSample>(&event)) {
        bag_.write(s_.imu_topic, record_time, imu_message(*imu, time));
        ++counts_.imu;
      } else if (const auto* ref = std::get_if<ReferencePose>(&event)) {
        bag_.write(s_.reference_topic, record_time, odometry_message(*ref, time));
        ++counts_.poses;
      } else {
        ++counts_.skipped;
      }
    } catch (const rosbag::BagException& e) {
      return Status::error(Status::Code::kIoError, s_.path + ": " + e.what());
    }
    return Status::ok();
  }

  Status close() override {
    if (!open_) return Status::ok();
    open_ = false;
    try {
      bag_.close();
    } catch (const rosbag::BagException& e) {
      return Status::error(Status::Code::kIoError, s_.path + ": " + e.what());
    }
    if (counts_.skipped > 0) spdlog::info("{}: {} auxiliary measurements have no place in the bag", s_.path, counts_.skipped);
    return Status::ok();
  }

  std::string path() const override { return s_.path; }
  RecordingCounts counts() const override { return counts_; }

 private:
  static ros::Time ros_time(double stamp) {
    double whole = std::floor(stamp);
    long long nsec = std::llround((stamp - whole) * 1e9);
    if (nsec >= 1000000000LL) {
      whole += 1.0;
      nsec -= 1000000000LL;
    }
    return ros::Time(static_cast<std::uint32_t>(whole), static_cast<std::uint32_t>(nsec));
  }

  Status cloud_message(const PointCloud& cloud, const ros::Time& time, sensor_msgs::PointCloud2& msg) const {
    const PackedCloud packed = packed_layout(cloud, layout_);
    msg.header.stamp = time;
    msg.header.frame_id = s_.lidar_frame;
    msg.height = packed.height;
    msg.width = packed.width;
    for (const PointFieldSpec& spec : packed.fields) {
      sensor_msgs::PointField f;
      f.name = spec.name;
      f.offset = spec.offset;
      f.datatype = spec.datatype;
      f.count = spec.count;
      msg.fields.push_back(f);
    }
    msg.point_step = packed.point_step;
    msg.row_step = packed.row_step;
    msg.is_bigendian = false;
    msg.is_dense = true;
    msg.data.resize(static_cast<std::size_t>(msg.row_step));
    return pack_points(cloud, layout_, packed, msg.data.data(), s_.path + ": the scan stamped " + std::to_string(cloud.stamp));
  }

  sensor_msgs::Imu imu_message(const ImuSample& sample, const ros::Time& time) const {
    sensor_msgs::Imu msg;
    msg.header.stamp = time;
    msg.header.frame_id = s_.imu_frame;
    msg.orientation.w = 1.0;
    msg.orientation_covariance[0] = -1.0;  // no orientation estimate
    msg.angular_velocity.x = sample.gyro.x();
    msg.angular_velocity.y = sample.gyro.y();
    msg.angular_velocity.z = sample.gyro.z();
    msg.linear_acceleration.x = sample.acc.x();
    msg.linear_acceleration.y = sample.acc.y();
    msg.linear_acceleration.z = sample.acc.z();
    return msg;
  }

  tf2_msgs::TFMessage extrinsic_message(const ros::Time& time) const {
    geometry_msgs::TransformStamped tf;
    tf.header.stamp = time;
    tf.header.frame_id = s_.imu_frame;
    tf.child_frame_id = s_.lidar_frame;
    const Vector3 t = metadata_.T_imu_lidar.translation();
    const Eigen::Quaterniond q = tum_quaternion(metadata_.T_imu_lidar.linear());
    tf.transform.translation.x = t.x();
    tf.transform.translation.y = t.y();
    tf.transform.translation.z = t.z();
    tf.transform.rotation.x = q.x();
    tf.transform.rotation.y = q.y();
    tf.transform.rotation.z = q.z();
    tf.transform.rotation.w = q.w();
    tf2_msgs::TFMessage msg;
    msg.transforms.push_back(tf);
    return msg;
  }

  nav_msgs::Odometry odometry_message(const ReferencePose& ref, const ros::Time& time) const {
    nav_msgs::Odometry msg;
    msg.header.stamp = time;
    msg.header.frame_id = s_.world_frame;
    msg.child_frame_id = s_.imu_frame;
    const Vector3 t = ref.T_world_imu.translation();
    const Eigen::Quaterniond q = tum_quaternion(ref.T_world_imu.linear());
    msg.pose.pose.position.x = t.x();
    msg.pose.pose.position.y = t.y();
    msg.pose.pose.position.z = t.z();
    msg.pose.pose.orientation.x = q.x();
    msg.pose.pose.orientation.y = q.y();
    msg.pose.pose.orientation.z = q.z();
    msg.pose.pose.orientation.w = q.w();
    return msg;
  }

  RosbagRecorderSettings s_;
  PointLayout layout_ = PointLayout::kCompact;
  RecordingMetadata metadata_;
  rosbag::Bag bag_;
  bool open_ = false;
  bool wrote_extrinsic_ = false;
  RecordingCounts counts_;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Recorder, tether::RosbagRecorder, "rosbag", "0.1.0",
              "writes a ROS 1 bag: PointCloud2 scans, Imu samples and Odometry reference poses")
