// The ROS 2 messages source/rosbag2 replays, read from their CDR (cdr.hpp) field by field in the
// order of their .msg definitions. Throws CdrError for data that ends early.
#pragma once

#include "cdr.hpp"

#include <tether/point_fields.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/types.hpp>

#include <ros_message_layout.hpp>

#include <string>
#include <utility>

namespace tether::ros2 {

/// std_msgs/msg/Header: the stamp [s]; `frame_id` gets the frame when given.
inline double read_header(CdrReader& r, std::string* frame_id) {
  const std::int32_t sec = r.i32();
  const std::uint32_t nsec = r.u32();
  std::string frame = r.string();
  if (frame_id) *frame_id = std::move(frame);
  return static_cast<double>(sec) + 1e-9 * static_cast<double>(nsec);
}

// The messages' fields, in the layout ROS 1 shares (ros_message_layout.hpp), read with the CDR
// reader and header above.
using ros_messages::read_imu;
using ros_messages::read_point_cloud;
using ros_messages::read_reference;
using ros_messages::read_tf_message;
using ros_messages::read_transforms;

}  // namespace tether::ros2
