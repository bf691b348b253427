// Reading a ROS 1 bag (format 2.0: uncompressed, bz2 or lz4 chunks) without rosbag_storage. open()
// parses and checks, with an error that names the file and the byte offset, every record a read
// will rely on: the version line, the file header, the index section (connection and chunk info
// records), and each chunk's header and the index records after it. A chunk is read (and
// decompressed) when a query reaches it, into buffers that keep their capacity, and kept while the
// last 64 MiB read hold it; every record its index points at is checked before any of its messages
// is handed out.
// The structure is read through a mapping of the file, the chunks with pread into those buffers:
// on a fresh mapping every page costs a fault, about 0.9 ms per MB on the 2-core VM against 0.25
// for pread's copy, and a source reads each page of a chunk once (lz4 bench bag: 291 ms a read
// through the mapping, 203 with pread).
// Format: http://wiki.ros.org/Bags/Format/2.0
//
// Threading: one reader, one thread. The messages handed out point into the reader's chunk
// buffer: they are valid until the next call to next().
#pragma once

#include <tether/status.hpp>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace tether::ros1 {

/// A connection record: a topic and the type of the messages on it.
struct Connection {
  std::uint32_t id = 0;
  std::string topic;
  std::string type;                         ///< the datatype, "sensor_msgs/PointCloud2"
  std::string md5sum;                       ///< of the type's definition, "*" for any
  std::size_t count = 0;                    ///< messages in the index
  std::uint64_t first_ns = 0, last_ns = 0;  ///< [ns] record times of its first and last message (when count > 0)
};

/// One message: its bytes as serialized (ROS 1 wire format), inside the reader's chunk buffer.
struct MessageView {
  const Connection* connection = nullptr;
  std::uint64_t time_ns = 0;  ///< [ns] the record (receive) time, not the header stamp
  const std::uint8_t* data = nullptr;
  std::uint32_t size = 0;
};

class BagReader {
 public:
  BagReader();
  ~BagReader();
  BagReader(const BagReader&) = delete;
  BagReader& operator=(const BagReader&) = delete;

  /// Maps the file and checks its structure (not yet the chunks' contents).
  Status open(const std::string& path);

  const std::string& path() const { return path_; }
  /// By id; those with no message in the index too.
  const std::vector<Connection>& connections() const { return connections_; }
  /// Messages in the index, of every connection. rosbag leaves out those recorded at time 0 (before
  /// ros::TIME_MIN), and so does this reader: they are neither counted nor read.
  std::size_t message_count() const { return entries_.size(); }
  std::size_t left_out_at_zero() const { return left_out_at_zero_; }
  /// [ns] record times of the first and last message (0 when there is none).
  std::uint64_t first_ns() const { return entries_.empty() ? 0 : entries_.front().time_ns; }
  std::uint64_t last_ns() const { return entries_.empty() ? 0 : entries_.back().time_ns; }

  /// The messages of some topics recorded in [begin_ns, end_ns], in record time order (messages
  /// recorded at the same time in the file's order), as rosbag::View gives them.
  class Query {
   public:
    /// How many messages the query gives in all.
    std::size_t size() const { return size_; }

   private:
    friend class BagReader;
    std::vector<bool> wanted_;  ///< by connection index
    std::size_t next_ = 0, end_ = 0, size_ = 0;
  };
  Query query(const std::vector<std::string>& topics, std::uint64_t begin_ns = 0,
              std::uint64_t end_ns = std::numeric_limits<std::uint64_t>::max()) const;

  /// The query's next message into `message` (valid until the next call); kEndOfStream at its end,
  /// kParseError for a chunk that does not decompress or whose records lie.
  Status next(Query& query, MessageView& message);

 private:
  struct Chunk {
    std::uint64_t at = 0, data_at = 0;
    std::string compression;
    std::uint32_t compressed = 0, uncompressed = 0;
    std::vector<std::uint32_t> offsets;  ///< of the records the index points at, in the uncompressed chunk
  };
  /// An index entry, found in the chunk once the chunk is loaded.
  struct Entry {
    std::uint64_t time_ns = 0;
    std::uint32_t chunk = 0;       ///< index in chunks_ (which are in file order)
    std::uint32_t slot = 0;        ///< index in the chunk's offsets
    std::uint32_t connection = 0;  ///< index in connections_
  };
  /// Where a message's data is in the loaded chunk.
  struct Located {
    std::uint32_t data_at = 0, size = 0;
  };
  /// A buffer that keeps its capacity from chunk to chunk and is not zero-filled when it grows.
  struct Buffer {
    struct Free {
      void operator()(std::uint8_t* p) const;
    };
    std::unique_ptr<std::uint8_t, Free> bytes;
    std::size_t capacity = 0;
    Buffer() = default;
    Buffer(Buffer&& o) noexcept : bytes(std::move(o.bytes)), capacity(std::exchange(o.capacity, 0)) {}
    Buffer& operator=(Buffer&& o) noexcept {
      bytes = std::move(o.bytes);
      capacity = std::exchange(o.capacity, 0);
      return *this;
    }
    /// At least `n` bytes, the first `keep` of them kept.
    void grow(std::size_t n, std::size_t keep);
  };

  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  struct Record;
  Status read_record(std::uint64_t at, Record& record) const;
  /// A chunk read and decompressed, with where its messages are.
  struct Loaded {
    std::uint32_t chunk = kNone;
    Buffer bytes;                  ///< the chunk, uncompressed
    std::uint32_t size = 0;        ///< of the chunk, uncompressed
    std::vector<Located> located;  ///< by slot
    std::uint64_t used = 0;        ///< when it was last read (for the cache's eviction)
  };

  Status load_chunk(std::uint32_t chunk);
  Status decompress(const Chunk& chunk, Loaded& into);
  Status check_records(const Chunk& chunk, Loaded& into) const;
  Status malformed(std::uint64_t at, const std::string& what) const;

  std::string path_;
  int fd_ = -1;
  const std::uint8_t* file_ = nullptr;  ///< mapped read-only, for open()
  std::uint64_t file_size_ = 0;
  std::vector<Connection> connections_;  ///< sorted by id
  std::vector<Chunk> chunks_;
  std::vector<Entry> entries_;  ///< sorted by (time, chunk, offset)
  std::size_t left_out_at_zero_ = 0;

  // The last chunks read, up to kCacheBytes of them (in 2 MiB pages): a bag whose writer wrote
  // topic after topic (scripts do) has chunks of one topic each, which a read in time order goes
  // back and forth between; and configure's look-ahead reads the first chunks again after it.
  static constexpr std::size_t kCacheBytes = 64u << 20;
  std::vector<Loaded> cache_;
  std::size_t current_ = 0;  ///< index in cache_ of the chunk read last
  std::size_t cached_bytes_ = 0;
  std::uint64_t clock_ = 0;
  Buffer spare_;       ///< an evicted chunk's buffer, for the next one
  Buffer compressed_;  ///< a compressed chunk as read
  struct Lz4;
  std::unique_ptr<Lz4> lz4_;  ///< the lz4 decoder, made for the first lz4 chunk
};

}  // namespace tether::ros1
