// The ROS 2 messages source/rosbag2 replays, read from their CDR (cdr.hpp) field by field in the
// order of their .msg definitions. Throws CdrError for data that ends early.
#pragma once

#include "cdr.hpp"

#include <tether/point_fields.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/types.hpp>

#include <string>
#include <vector>

namespace tether::ros2 {

/// std_msgs/msg/Header: the stamp [s] (frame_id is skipped).
inline double read_header(CdrReader& r) {
  const std::int32_t sec = r.i32();
  const std::uint32_t nsec = r.u32();
  r.string();  // frame_id
  return static_cast<double>(sec) + 1e-9 * static_cast<double>(nsec);
}

inline Vector3 read_vector(CdrReader& r) {
  const double x = r.f64(), y = r.f64(), z = r.f64();
  return Vector3(x, y, z);
}

/// geometry_msgs/msg/Pose (position, then the orientation as x y z w).
inline Isometry3 read_pose(CdrReader& r) {
  Isometry3 T = Isometry3::Identity();
  const double x = r.f64(), y = r.f64(), z = r.f64();
  const double qx = r.f64(), qy = r.f64(), qz = r.f64(), qw = r.f64();
  T.translation() = Vector3(x, y, z);
  T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
  return T;
}

/// sensor_msgs/msg/PointCloud2 up to its data, which `packed.data` points at in the reader's buffer.
inline void read_point_cloud(CdrReader& r, PackedCloud& packed) {
  packed.stamp = read_header(r);
  packed.height = r.u32();
  packed.width = r.u32();
  const std::uint32_t n_fields = r.u32();
  packed.fields.clear();
  for (std::uint32_t i = 0; i < n_fields; ++i) {  // each field takes at least 13 bytes: the count cannot run away
    PointFieldSpec f;
    f.name = r.string();
    f.offset = r.u32();
    f.datatype = r.u8();
    f.count = r.u32();
    packed.fields.push_back(std::move(f));
  }
  packed.is_bigendian = r.boolean();
  packed.point_step = r.u32();
  packed.row_step = r.u32();
  std::uint32_t size = 0;
  packed.data = r.bytes(size);
  packed.data_size = size;
}

/// sensor_msgs/msg/Imu: the stamp, angular velocity and linear acceleration, as recorded.
inline ImuSample read_imu(CdrReader& r) {
  ImuSample sample;
  sample.stamp = read_header(r);
  r.skip_f64(4 + 9);  // orientation and its covariance
  sample.gyro = read_vector(r);
  r.skip_f64(9);
  sample.acc = read_vector(r);
  return sample;
}

/// nav_msgs/msg/Odometry (`odometry`) or geometry_msgs/msg/PoseStamped: the stamp and the pose.
/// `child` gets an Odometry's child_frame_id.
inline ReferencePose read_reference(CdrReader& r, bool odometry, std::string* child = nullptr) {
  ReferencePose ref;
  ref.stamp = read_header(r);
  if (odometry) {
    std::string frame = r.string();  // child_frame_id
    if (child) *child = std::move(frame);
  }
  ref.T_world_imu = read_pose(r);
  return ref;
}

/// tf2_msgs/msg/TFMessage: its transforms (header, child_frame_id, translation, rotation x y z w).
inline std::vector<StampedTransform> read_transforms(CdrReader& r) {
  std::vector<StampedTransform> out;
  const std::uint32_t n = r.u32();
  for (std::uint32_t i = 0; i < n; ++i) {  // each transform takes at least 72 bytes: the count cannot run away
    StampedTransform t;
    const std::int32_t sec = r.i32();
    const std::uint32_t nsec = r.u32();
    t.stamp = static_cast<double>(sec) + 1e-9 * static_cast<double>(nsec);
    t.parent = r.string();
    t.child = r.string();
    t.T_parent_child = read_pose(r);
    out.push_back(std::move(t));
  }
  return out;
}

/// The finite transforms of a tf2_msgs/msg/TFMessage into `tf`.
inline void read_tf_message(CdrReader& r, StaticTransforms& tf) {
  for (const StampedTransform& t : read_transforms(r)) {
    if (t.T_parent_child.matrix().allFinite()) tf.add(t.parent, t.child, t.T_parent_child);
  }
}

}  // namespace tether::ros2
