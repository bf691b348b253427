// The two storage formats of ROS 2 bags, read without ROS 2: SQLite 3 (.db3, rosbag2's default up
// to Humble) and MCAP (.mcap, the default from Iron; chunked or not, zstd or lz4 chunks, with or
// without a summary section).
#pragma once

#include <tether/status.hpp>

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace tether::ros2 {

/// One serialized message. Its bytes are not copied: they lie in the reader's buffer (the record
/// read, or the chunk decompressed) or SQLite's row, valid until the reader's next call.
struct RawMessage {
  std::string topic;
  std::string type;               ///< its channel's or topic's type: a topic may carry several
  std::uint64_t log_time_ns = 0;  ///< when it was recorded
  const std::uint8_t* data = nullptr;  ///< CDR
  std::size_t size = 0;
};

class StorageReader {
 public:
  virtual ~StorageReader() = default;
  /// topic -> type ("sensor_msgs/msg/PointCloud2"); a topic recorded with several types has its
  /// first channel's (or row's), and its other messages say theirs in RawMessage::type.
  virtual const std::map<std::string, std::string>& topics() const = 0;
  /// Only these topics are returned from now on.
  virtual void select(const std::vector<std::string>& topics) = 0;
  /// The next message in the file's order; kEndOfStream at the end, another error (that names the
  /// file and the byte offset or row) when the file is broken.
  virtual Status next(RawMessage& message) = 0;
};

/// CRC-32 (ISO-HDLC, as zlib's crc32 and MCAP compute it) of `size` bytes, continuing `crc` (0 to start).
std::uint32_t crc32(std::uint32_t crc, const std::uint8_t* data, std::size_t size);

/// Opens `path` (.db3 or .mcap, by content). A file cut short (a recording that was not closed)
/// gives the messages before the cut; one whose structure lies is an error.
Result<std::unique_ptr<StorageReader>> open_storage(const std::string& path);

}  // namespace tether::ros2
