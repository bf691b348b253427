// The messages the bag sources replay, field by field in the order of their .msg definitions,
// which ROS 1 and ROS 2 share: only the encoding differs (ROS 1's packed little-endian bytes,
// ROS 2's CDR) and the header (ROS 1's has a seq). A source's reader type R gives
//   u8() u32() f64() string() bytes(count) skip_f64(n)
// and its namespace a `double read_header(R&, std::string* frame_id)`, found by argument-dependent
// lookup; both throw for a message that ends early. Fields after the last one used are not read.
// Private to the modules that include it (source/rosbag, source/rosbag2, their fuzzers): not SDK API.
#pragma once

#include <tether/point_fields.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/types.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace tether::ros_messages {

template <class R>
Vector3 read_vector(R& r) {
  const double x = r.f64(), y = r.f64(), z = r.f64();
  return Vector3(x, y, z);
}

/// geometry_msgs Pose (position, then the orientation as x y z w), or a Transform (translation,
/// rotation): the same layout.
template <class R>
Isometry3 read_pose(R& r) {
  const double x = r.f64(), y = r.f64(), z = r.f64();
  const double qx = r.f64(), qy = r.f64(), qz = r.f64(), qw = r.f64();
  return ros_pose(x, y, z, qx, qy, qz, qw);
}

/// sensor_msgs PointCloud2 up to its data, which `packed.data` points at in the reader's buffer.
template <class R>
void read_point_cloud(R& r, PackedCloud& packed, std::string* frame_id = nullptr) {
  packed.stamp = read_header(r, frame_id);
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
  packed.is_bigendian = r.u8() != 0;
  packed.point_step = r.u32();
  packed.row_step = r.u32();
  std::uint32_t size = 0;
  packed.data = r.bytes(size);
  packed.data_size = size;
}

/// sensor_msgs Imu: the stamp, angular velocity and linear acceleration, as recorded.
template <class R>
ImuSample read_imu(R& r, std::string* frame_id = nullptr) {
  ImuSample sample;
  sample.stamp = read_header(r, frame_id);
  r.skip_f64(4 + 9);  // orientation and its covariance
  sample.gyro = read_vector(r);
  r.skip_f64(9);
  sample.acc = read_vector(r);
  return sample;
}

/// nav_msgs Odometry (`odometry`) or geometry_msgs PoseStamped: the stamp and the pose. `child`
/// gets an Odometry's child_frame_id.
template <class R>
ReferencePose read_reference(R& r, bool odometry, std::string* child = nullptr) {
  ReferencePose ref;
  ref.stamp = read_header(r, nullptr);
  if (odometry) {
    const auto frame = r.string();
    if (child) child->assign(frame);
  }
  ref.T_world_imu = read_pose(r);
  return ref;
}

/// tf2_msgs TFMessage: its transforms (header, child_frame_id, translation, rotation x y z w).
template <class R>
std::vector<StampedTransform> read_transforms(R& r) {
  std::vector<StampedTransform> out;
  const std::uint32_t n = r.u32();
  for (std::uint32_t i = 0; i < n; ++i) {  // each transform takes at least 72 bytes: the count cannot run away
    StampedTransform t;
    t.stamp = read_header(r, &t.parent);
    t.child = r.string();
    t.T_parent_child = read_pose(r);
    out.push_back(std::move(t));
  }
  return out;
}

/// The finite transforms of a tf2_msgs TFMessage into `tf`.
template <class R>
void read_tf_message(R& r, StaticTransforms& tf) {
  for (const StampedTransform& t : read_transforms(r))
    if (t.T_parent_child.matrix().allFinite()) tf.add(t.parent, t.child, t.T_parent_child);
}

}  // namespace tether::ros_messages
