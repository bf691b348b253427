// The ROS 1 messages source/rosbag replays, read from their serialized bytes field by field in the
// order of their .msg definitions. ROS 1's wire format is packed and little-endian, with no
// alignment: a string is a uint32 length and its bytes (no NUL), an array a uint32 count and the
// elements, a fixed array just the elements, a time a uint32 sec and a uint32 nsec. Every read is
// bounds checked: MessageError for a message that ends before its fields do. Bytes after the last
// field are not looked at (roscpp does not either).
#pragma once

#include <tether/point_fields.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/types.hpp>

#include <ros_message_layout.hpp>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace tether::ros1 {

/// A message type: its name and the md5sum of its definition, which a bag's connection header
/// carries and rosbag's MessageInstance::instantiate compares (the values of Debian's
/// ros::message_traits::MD5Sum<sensor_msgs::PointCloud2> and the like).
struct MessageType {
  const char* name;
  const char* md5sum;
};
constexpr MessageType kPointCloud2{"sensor_msgs/PointCloud2", "1158d486dd51d683ce2f1be655c3c181"};
constexpr MessageType kImu{"sensor_msgs/Imu", "6a62c6daae103f4ff57a132d6f95cec2"};
constexpr MessageType kOdometry{"nav_msgs/Odometry", "cd5e73d190d741a2f92e81eda573aca7"};
constexpr MessageType kPoseStamped{"geometry_msgs/PoseStamped", "d3812c3cbc69362b77dc0b19b345f8f5"};
constexpr MessageType kTfMessage{"tf2_msgs/TFMessage", "94810edda583a504dfda3829e70d7eec"};

/// Whether a connection of `type` and `md5sum` carries `expected` messages: the md5sums match, as
/// rosbag's instantiate asks, or the connection's is "*" (any) and it names the type.
inline bool is_a(const std::string& type, const std::string& md5sum, const MessageType& expected) {
  return md5sum == expected.md5sum || (md5sum == "*" && type == expected.name);
}

/// Thrown for a message that ends early; the source turns it into a Status that names the file,
/// topic and message.
struct MessageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class MessageReader {
 public:
  MessageReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  std::uint8_t u8() { return read<std::uint8_t>(); }
  std::uint32_t u32() { return read<std::uint32_t>(); }
  double f64() { return read<double>(); }

  /// In place (valid while the buffer is).
  std::string_view string() {
    const std::uint32_t n = u32();
    need(n);
    const std::string_view s(reinterpret_cast<const char*>(data_ + offset_), n);
    offset_ += n;
    return s;
  }

  /// A uint8[]: its bytes in place (valid while the buffer is).
  const std::uint8_t* bytes(std::uint32_t& count) {
    count = u32();
    need(count);
    const std::uint8_t* p = data_ + offset_;
    offset_ += count;
    return p;
  }

  void skip_f64(std::size_t n) {
    need(8 * n);
    offset_ += 8 * n;
  }

 private:
  void need(std::size_t n) const {
    // roscpp's words for it ("Buffer Overrun"), so that the error reads as it did through roscpp.
    if (n > size_ - offset_)
      throw MessageError("Buffer Overrun: " + std::to_string(n) + " bytes needed at byte " + std::to_string(offset_) + " of " +
                         std::to_string(size_));
  }

  template <typename T>
  T read() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, data_ + offset_, sizeof(T));  // the wire is little-endian, as are the hosts tether builds for
    offset_ += sizeof(T);
    return v;
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;  ///< <= size_
};

inline double stamp_seconds(std::uint32_t sec, std::uint32_t nsec) {
  return static_cast<double>(sec) + 1e-9 * static_cast<double>(nsec);
}

/// std_msgs/Header (seq, stamp, frame_id): the stamp [s]; `frame_id` gets the frame when given.
inline double read_header(MessageReader& r, std::string* frame_id = nullptr) {
  r.u32();  // seq
  const std::uint32_t sec = r.u32();
  const std::uint32_t nsec = r.u32();
  const std::string_view frame = r.string();
  if (frame_id) frame_id->assign(frame);
  return stamp_seconds(sec, nsec);
}

// The messages' fields, in the layout ROS 2 shares (ros_message_layout.hpp), read with the reader
// and header above.
using ros_messages::read_imu;
using ros_messages::read_point_cloud;
using ros_messages::read_reference;
using ros_messages::read_transforms;

}  // namespace tether::ros1
