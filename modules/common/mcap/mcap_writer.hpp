// Writing MCAP files (https://mcap.dev/spec): a header with a profile ("ros2" for rosbag2's bags,
// "" for sink/mcap's Foxglove recordings), schemas, channels and messages in chunks (uncompressed,
// zstd or lz4) each followed by its message indexes, then a summary section (schemas, channels,
// statistics, chunk indexes), its summary offsets and the footer, with the CRCs the specification
// defines. Shared by recorder/rosbag2 and sink/mcap (compiled into each).
//
// Errors name the file: the first one (cannot create, a short write on a full disk, a failed
// close) is kept, and every later call returns it.
#pragma once

#include <tether/status.hpp>

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace tether::mcap {

enum class Compression { kNone, kZstd, kLz4 };

/// CRC-32 (ISO-HDLC: zlib's) of `data`, continuing from `crc`.
std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc = 0);

class Writer {
 public:
  Writer() = default;
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Creates `path` and writes the magic and header. Chunks close when their records reach
  /// `chunk_size` bytes.
  Status open(const std::string& path, const std::string& profile, Compression compression, std::size_t chunk_size = 4u << 20);
  /// Returns the schema's id (from 1). Schemas and channels are written to the data section (outside
  /// chunks, so that a reader that scans the file meets them before their messages) and again in
  /// the summary.
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  /// Returns the channel's id (from 1).
  std::uint16_t add_channel(std::uint16_t schema, const std::string& topic, const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  /// Appends a message (log time = publish time = `time_ns`).
  Status write(std::uint16_t channel, std::uint64_t time_ns, const std::vector<std::uint8_t>& data) {
    return write(channel, time_ns, data.data(), data.size());
  }
  Status write(std::uint16_t channel, std::uint64_t time_ns, const void* data, std::size_t size);
  /// Writes the last chunk, the summary and the footer; closes the file.
  Status close();
  /// The first error so far (ok when none).
  const Status& status() const { return status_; }

 private:
  struct Schema {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct Channel {
    std::uint16_t id, schema;
    std::string topic, encoding;
    std::map<std::string, std::string> metadata;
  };
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
    std::uint64_t index_length;
    std::uint64_t compressed_size, uncompressed_size;
  };

  Status flush_chunk();
  Status emit(const std::vector<std::uint8_t>& bytes);

  std::FILE* file_ = nullptr;
  std::string path_;
  Compression compression_ = Compression::kNone;
  std::size_t chunk_size_ = 0;
  std::uint64_t offset_ = 0;  ///< bytes written so far
  std::uint32_t data_crc_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<std::uint16_t, std::uint32_t> sequences_;
  std::map<std::uint16_t, std::uint64_t> message_counts_;
  std::uint64_t message_count_ = 0, first_time_ = 0, last_time_ = 0;
  // The open chunk: its records, per-channel (log time, offset in the chunk), time range.
  std::vector<std::uint8_t> chunk_;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  Status status_;  ///< the first error; later calls return it
};

}  // namespace tether::mcap
