#include "bag_reader.hpp"

#include <bzlib.h>
#include <fcntl.h>
#include <lz4frame.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <map>
#include <new>
#include <set>
#include <string_view>

namespace tether::ros1 {
namespace {

enum Op : std::uint8_t {
  kMessageDefinition = 0x01,
  kMessageData = 0x02,
  kFileHeader = 0x03,
  kIndexData = 0x04,
  kChunkRecord = 0x05,
  kChunkInfo = 0x06,
  kConnection = 0x07
};
constexpr char kVersionLine[] = "#ROSBAG V2.0\n";
constexpr std::uint64_t kVersionLength = sizeof(kVersionLine) - 1;
// rosbag writes chunks of 768 KiB (or one message, when it is larger); a claim of more than 1 GiB
// is a corrupt header, not something to allocate.
constexpr std::uint32_t kMaxChunk = 1u << 30;

template <typename T>
T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

/// A record header: fields of <u32 length><name>=<value> that exactly fill `size` bytes (rosbag
/// reads past the end of one that does not), each given to `take(name, value)`.
template <typename Take>
bool parse_fields(const std::uint8_t* p, std::size_t size, std::string& why, Take take) {
  std::size_t at = 0;
  while (at < size) {
    if (size - at < 4) {
      why = "a header field's length is cut short";
      return false;
    }
    const std::uint32_t n = load<std::uint32_t>(p + at);
    at += 4;
    if (n > size - at) {
      why = "a header field of " + std::to_string(n) + " bytes runs past the header's " + std::to_string(size);
      return false;
    }
    const std::string_view field(reinterpret_cast<const char*>(p + at), n);
    at += n;
    const std::size_t eq = field.find('=');
    if (eq == std::string_view::npos) {
      why = "a header field without '='";
      return false;
    }
    take(field.substr(0, eq), field.substr(eq + 1));
  }
  return true;
}

using Fields = std::map<std::string, std::string, std::less<>>;

bool parse_fields(const std::uint8_t* p, std::size_t size, Fields& fields, std::string& why) {
  return parse_fields(p, size, why,
                      [&](std::string_view name, std::string_view value) { fields[std::string(name)] = std::string(value); });
}

/// A field of a fixed-size type; false when absent or of another size (rosbag throws for those).
template <typename T>
bool field(const Fields& fields, std::string_view name, T& value) {
  const auto it = fields.find(name);
  if (it == fields.end() || it->second.size() != sizeof(T)) return false;
  std::memcpy(&value, it->second.data(), sizeof(T));
  return true;
}

std::string text_field(const Fields& fields, std::string_view name) {
  const auto it = fields.find(name);
  return it == fields.end() ? "" : it->second;
}

// The largest LZ4 frame block (4 MiB): with this much room past the chunk's claim, every block is
// decoded in place, none through the decoder's own buffer.
constexpr std::size_t kLz4MaxBlock = 4u << 20;
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
constexpr bool kCheckLz4Checksum = false;  // a fuzzer cannot forge checksums: without them it reaches the records
#else
constexpr bool kCheckLz4Checksum = true;
#endif

// Chunks take MiBs: in 2 MiB pages, where the kernel gives them (transparent huge pages on
// request), a new buffer costs a fault per 2 MiB, not per 4 KiB. Faults measured 20 to 35 us a
// page on the 2-core VM: 32 MiB of new 4 KiB pages took longer than decompressing them.
constexpr std::size_t kBufferPage = 2u << 20;

std::size_t in_pages(std::size_t n) { return (n + kBufferPage - 1) / kBufferPage * kBufferPage; }

std::uint32_t rotl(std::uint32_t x, int r) { return (x << r) | (x >> (32 - r)); }

/// XXH32 as the xxHash specification (doc/xxhash_spec.md) defines it: the LZ4 frame's content
/// checksum, with seed 0. Debian's liblz4 checks it at about 1.5 GB/s, two thirds of its frame
/// decoder's time on the bench's lidar bag (115 ms, 42 without the check); these four independent
/// lanes run at about 7 GB/s (15 ms).
std::uint32_t xxh32(const std::uint8_t* p, std::size_t n) {
  constexpr std::uint32_t k1 = 0x9E3779B1u, k2 = 0x85EBCA77u, k3 = 0xC2B2AE3Du, k4 = 0x27D4EB2Fu, k5 = 0x165667B1u;
  const std::uint8_t* const end = p + n;
  std::uint32_t h = 0;
  if (n >= 16) {
    std::uint32_t a1 = k1 + k2, a2 = k2, a3 = 0, a4 = 0u - k1;
    for (; end - p >= 16; p += 16) {
      a1 = rotl(a1 + load<std::uint32_t>(p) * k2, 13) * k1;
      a2 = rotl(a2 + load<std::uint32_t>(p + 4) * k2, 13) * k1;
      a3 = rotl(a3 + load<std::uint32_t>(p + 8) * k2, 13) * k1;
      a4 = rotl(a4 + load<std::uint32_t>(p + 12) * k2, 13) * k1;
    }
    h = rotl(a1, 1) + rotl(a2, 7) + rotl(a3, 12) + rotl(a4, 18);
  } else {
    h = k5;
  }
  h += static_cast<std::uint32_t>(n);
  for (; end - p >= 4; p += 4) h = rotl(h + load<std::uint32_t>(p) * k3, 17) * k4;
  for (; p < end; ++p) h = rotl(h + *p * k5, 11) * k1;
  h ^= h >> 15;
  h *= k2;
  h ^= h >> 13;
  h *= k3;
  h ^= h >> 16;
  return h;
}

/// BZ2 decompression into `out` that grows it as the stream produces (not trusting the chunk's
/// claim), stopping one byte past `limit`. `grow(n, keep)` gives a buffer of at least n bytes
/// that begins with the `keep` bytes produced so far.
template <typename Grow>
bool bz2_decompress(const std::uint8_t* in, std::size_t in_size, std::size_t limit, Grow grow, std::size_t& size,
                    std::string& why) {
  bz_stream s{};
  if (BZ2_bzDecompressInit(&s, 0, 0) != BZ_OK) {
    why = "no bz2 stream";
    return false;
  }
  s.next_in = reinterpret_cast<char*>(const_cast<std::uint8_t*>(in));
  s.avail_in = static_cast<unsigned>(in_size);
  size = 0;
  int rc = BZ_OK;
  while (rc == BZ_OK && size <= limit) {
    const std::size_t step = std::min<std::size_t>(std::max<std::size_t>(size, 1 << 16), limit + 1 - size);
    std::uint8_t* out = grow(size + step, size);
    s.next_out = reinterpret_cast<char*>(out + size);
    s.avail_out = static_cast<unsigned>(step);
    rc = BZ2_bzDecompress(&s);
    size += step - s.avail_out;
    if (rc == BZ_OK && s.avail_in == 0 && s.avail_out > 0) rc = BZ_UNEXPECTED_EOF;  // input done, stream not
  }
  BZ2_bzDecompressEnd(&s);
  if (rc == BZ_STREAM_END) return true;
  why = rc == BZ_OK                 ? "it holds more than the chunk claims"
        : rc == BZ_UNEXPECTED_EOF   ? "the bz2 data ends before its stream does"
        : rc == BZ_DATA_ERROR_MAGIC ? "not bz2 data"
        : rc == BZ_DATA_ERROR       ? "the bz2 data is corrupt"
        : rc == BZ_MEM_ERROR        ? "out of memory"
                                    : "bz2 error " + std::to_string(rc);
  return false;
}

/// `n` bytes at `at` of the file, through the page cache.
bool read_at(int fd, std::uint64_t at, std::uint8_t* to, std::size_t n) {
  while (n > 0) {
    const ssize_t got = ::pread(fd, to, n, static_cast<off_t>(at));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) return false;
    to += got;
    at += static_cast<std::uint64_t>(got);
    n -= static_cast<std::size_t>(got);
  }
  return true;
}

}  // namespace

// roslz4, which rosbag writes lz4 chunks with, writes the LZ4 frame format (independent blocks, a
// content checksum): liblz4's frame decoder reads it straight into the chunk buffer, where
// roslz4_buffToBuffDecompress goes through a block buffer of its own and a slower checksum.
struct BagReader::Lz4 {
  LZ4F_dctx* dctx = nullptr;
  Lz4() {
    if (LZ4F_isError(LZ4F_createDecompressionContext(&dctx, LZ4F_VERSION))) dctx = nullptr;
  }
  ~Lz4() { LZ4F_freeDecompressionContext(dctx); }
  Lz4(const Lz4&) = delete;
  Lz4& operator=(const Lz4&) = delete;
};

struct BagReader::Record {
  std::uint64_t at = 0;  ///< where the record starts
  Fields fields;
  std::uint64_t data_at = 0;
  std::uint32_t data_size = 0;
};

void BagReader::Buffer::Free::operator()(std::uint8_t* p) const { std::free(p); }

void BagReader::Buffer::grow(std::size_t n, std::size_t keep) {
  if (n <= capacity) return;
  const std::size_t grown = in_pages(std::max(n, capacity + capacity / 2));
  std::unique_ptr<std::uint8_t, Free> more(static_cast<std::uint8_t*>(std::aligned_alloc(kBufferPage, grown)));
  if (!more) throw std::bad_alloc();
  ::madvise(more.get(), grown, MADV_HUGEPAGE);  // a hint: without huge pages, 4 KiB ones
  if (keep > 0) std::memcpy(more.get(), bytes.get(), keep);
  bytes = std::move(more);
  capacity = grown;
}

BagReader::BagReader() = default;

BagReader::~BagReader() {
  if (file_ != nullptr) ::munmap(const_cast<std::uint8_t*>(file_), file_size_);
  if (fd_ >= 0) ::close(fd_);
}

Status BagReader::malformed(std::uint64_t at, const std::string& what) const {
  return Status::error(Status::Code::kParseError, path_ + ": malformed ROS 1 bag at byte " + std::to_string(at) + ": " + what);
}

// <u32 header length><header><u32 data length><data>, all inside the file.
Status BagReader::read_record(std::uint64_t at, Record& record) const {
  record = Record{};
  record.at = at;
  if (at > file_size_ || file_size_ - at < 8)
    return malformed(at, "a record would start here, but the file ends at byte " + std::to_string(file_size_));
  const std::uint32_t header_size = load<std::uint32_t>(file_ + at);
  if (header_size > file_size_ - at - 8)
    return malformed(at, "a record header claims " + std::to_string(header_size) + " bytes, past the end of the file (" +
                             std::to_string(file_size_) + " bytes)");
  std::string why;
  if (!parse_fields(file_ + at + 4, header_size, record.fields, why)) return malformed(at, why);
  record.data_size = load<std::uint32_t>(file_ + at + 4 + header_size);
  record.data_at = at + 8 + header_size;
  if (record.data_size > file_size_ - record.data_at)
    return malformed(at, "a record's data claims " + std::to_string(record.data_size) + " bytes, past the end of the file (" +
                             std::to_string(file_size_) + " bytes)");
  return Status::ok();
}

Status BagReader::open(const std::string& path) {
  path_ = path;
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  struct stat st {};
  if (fd_ < 0 || ::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode))
    return Status::error(Status::Code::kIoError, path + ": cannot open");
  file_size_ = static_cast<std::uint64_t>(st.st_size);
  if (file_size_ > 0) {
    void* mapped = ::mmap(nullptr, file_size_, PROT_READ, MAP_PRIVATE, fd_, 0);
    if (mapped == MAP_FAILED) return Status::error(Status::Code::kIoError, path + ": cannot map: " + std::strerror(errno));
    file_ = static_cast<const std::uint8_t*>(mapped);
  }
  char version_line[kVersionLength] = {};
  if (file_size_ > 0) std::memcpy(version_line, file_, std::min(file_size_, kVersionLength));
  if (std::memcmp(version_line, kVersionLine, kVersionLength) != 0) {
    if (std::memcmp(version_line, "#ROSBAG V", 9) == 0)
      return Status::error(Status::Code::kUnsupported, path + ": bag format " + std::string(version_line + 9, 3) +
                                                           " (only 2.0 is read; `rosbag fix` converts older bags)");
    return Status::error(Status::Code::kParseError, path + ": not a ROS 1 bag (no '#ROSBAG V2.0' line at byte 0)");
  }

  Record header;
  if (Status s = read_record(kVersionLength, header); !s) return s;
  std::uint8_t op = 0;
  std::uint64_t index_at = 0;
  std::uint32_t connection_count = 0, chunk_count = 0;
  if (!field(header.fields, "op", op) || op != kFileHeader || !field(header.fields, "index_pos", index_at) ||
      !field(header.fields, "conn_count", connection_count) || !field(header.fields, "chunk_count", chunk_count))
    return malformed(header.at, "no file header record (op, index_pos, conn_count, chunk_count)");
  if (index_at == 0)
    return Status::error(Status::Code::kParseError,
                         path + ": the bag has no index (a recording that was not closed; `rosbag reindex` rebuilds it)");
  if (index_at >= file_size_ || index_at < header.data_at + header.data_size)
    return Status::error(Status::Code::kParseError,
                         path + ": the file header puts the index at byte " + std::to_string(index_at) + ", outside the file's " +
                             std::to_string(file_size_) + " bytes: a bag cut short (`rosbag reindex` rebuilds the index)");

  // The index section: the connection records, then the chunk info records.
  std::uint64_t at = index_at;
  std::map<std::uint32_t, Connection> by_id;  // the first record of an id counts, as in rosbag
  for (std::uint32_t i = 0; i < connection_count; ++i) {
    Record record;
    if (Status s = read_record(at, record); !s) return s;
    Connection c;
    c.topic = text_field(record.fields, "topic");
    if (!field(record.fields, "op", op) || op != kConnection || !field(record.fields, "conn", c.id) || c.topic.empty())
      return malformed(at, "connection record " + std::to_string(i + 1) + " of " + std::to_string(connection_count) +
                               " is not one (op, conn, topic)");
    Fields connection_header;
    std::string why;
    if (!parse_fields(file_ + record.data_at, record.data_size, connection_header, why))
      return malformed(at, "the connection header of " + c.topic + ": " + why);
    c.type = text_field(connection_header, "type");
    c.md5sum = text_field(connection_header, "md5sum");
    by_id.emplace(c.id, std::move(c));
    at = record.data_at + record.data_size;
  }
  for (auto& [id, c] : by_id) connections_.push_back(std::move(c));
  const auto connection_index = [&](std::uint32_t id) {
    const auto it = std::lower_bound(connections_.begin(), connections_.end(), id,
                                     [](const Connection& c, std::uint32_t v) { return c.id < v; });
    return it != connections_.end() && it->id == id ? static_cast<std::uint32_t>(it - connections_.begin()) : kNone;
  };

  struct ChunkInfo {
    std::uint64_t at, chunk_at;
    std::size_t connections;
  };
  std::vector<ChunkInfo> infos;
  for (std::uint32_t i = 0; i < chunk_count; ++i) {
    Record record;
    if (Status s = read_record(at, record); !s) return s;
    std::uint32_t version = 0, count = 0;
    std::uint64_t chunk_at = 0, start = 0, end = 0;
    if (!field(record.fields, "op", op) || op != kChunkInfo || !field(record.fields, "ver", version) || version != 1 ||
        !field(record.fields, "chunk_pos", chunk_at) || !field(record.fields, "start_time", start) ||
        !field(record.fields, "end_time", end) || !field(record.fields, "count", count))
      return malformed(at, "chunk info record " + std::to_string(i + 1) + " of " + std::to_string(chunk_count) +
                               " is not one (op, ver 1, chunk_pos, start_time, end_time, count)");
    // rosbag reads `count` (connection, count) pairs whatever the data length says.
    if (static_cast<std::uint64_t>(count) * 8 != record.data_size)
      return malformed(at, "a chunk info record of " + std::to_string(count) + " connections has " +
                               std::to_string(record.data_size) + " bytes of data, not " +
                               std::to_string(8 * std::uint64_t{count}));
    std::set<std::uint32_t> ids;
    for (std::uint32_t k = 0; k < count; ++k) ids.insert(load<std::uint32_t>(file_ + record.data_at + 8 * k));
    infos.push_back({at, chunk_at, ids.size()});
    at = record.data_at + record.data_size;
  }

  // Each chunk: its header, then one index record per connection in it.
  for (const ChunkInfo& info : infos) {
    Record record;
    if (info.chunk_at < kVersionLength || info.chunk_at >= index_at)
      return malformed(info.at, "a chunk info record puts its chunk at byte " + std::to_string(info.chunk_at) +
                                    ", outside the data section (bytes " + std::to_string(kVersionLength) + " to " +
                                    std::to_string(index_at) + ")");
    if (Status s = read_record(info.chunk_at, record); !s) return s;
    Chunk chunk;
    chunk.at = info.chunk_at;
    chunk.data_at = record.data_at;
    chunk.compressed = record.data_size;
    chunk.compression = text_field(record.fields, "compression");
    if (!field(record.fields, "op", op) || op != kChunkRecord || !field(record.fields, "size", chunk.uncompressed))
      return malformed(chunk.at, "no chunk record here (op, compression, size)");
    if (chunk.compression != "none" && chunk.compression != "bz2" && chunk.compression != "lz4")
      return Status::error(Status::Code::kUnsupported, path + ": the chunk at byte " + std::to_string(chunk.at) +
                                                           " is compressed with '" + chunk.compression +
                                                           "' (none, bz2 and lz4 are read)");
    const std::string sizes = std::to_string(chunk.compressed) + " bytes to " + std::to_string(chunk.uncompressed);
    if (chunk.uncompressed > kMaxChunk) return malformed(chunk.at, "a chunk of " + sizes);
    if (chunk.compression == "none" && chunk.compressed != chunk.uncompressed)
      return malformed(chunk.at, "an uncompressed chunk of " + sizes);
    if (chunk.compression == "lz4" && chunk.uncompressed > 256ull * chunk.compressed + 4096)  // lz4 expands 255 times at most
      return malformed(chunk.at, "an lz4 chunk of " + sizes + ", more than lz4 expands to");
    at = record.data_at + record.data_size;
    const auto chunk_index = static_cast<std::uint32_t>(chunks_.size());
    for (std::size_t i = 0; i < info.connections; ++i) {
      Record index;
      if (Status s = read_record(at, index); !s) return s;
      std::uint32_t version = 0, id = 0, count = 0;
      if (!field(index.fields, "op", op) || op != kIndexData || !field(index.fields, "ver", version) || version != 1 ||
          !field(index.fields, "conn", id) || !field(index.fields, "count", count))
        return malformed(at, "index record " + std::to_string(i + 1) + " of " + std::to_string(info.connections) +
                                 " after the chunk at byte " + std::to_string(chunk.at) + " is not one (op, ver 1, conn, count)");
      const std::uint32_t c = connection_index(id);
      if (c == kNone)
        return malformed(at, "an index record of connection " + std::to_string(id) + ", which no connection record defines");
      if (static_cast<std::uint64_t>(count) * 12 != index.data_size)
        return malformed(at, "an index record of " + std::to_string(count) + " messages has " + std::to_string(index.data_size) +
                                 " bytes of data, not " + std::to_string(12 * std::uint64_t{count}));
      Connection& connection = connections_[c];
      for (std::uint32_t k = 0; k < count; ++k) {
        const std::uint8_t* e = file_ + index.data_at + 12 * std::uint64_t{k};
        const std::uint32_t sec = load<std::uint32_t>(e), nsec = load<std::uint32_t>(e + 4), offset = load<std::uint32_t>(e + 8);
        if (nsec >= 1000000000u)  // not a time: rosbag's ros::Time throws normalizing it
          return malformed(at, "an index entry at " + std::to_string(sec) + " s and " + std::to_string(nsec) + " ns");
        if (sec == 0 && nsec == 0) {  // before ros::TIME_MIN: rosbag leaves it out of its index
          ++left_out_at_zero_;
          continue;
        }
        const std::uint64_t t = std::uint64_t{sec} * 1000000000u + nsec;
        entries_.push_back({t, chunk_index, static_cast<std::uint32_t>(chunk.offsets.size()), c});
        chunk.offsets.push_back(offset);
        connection.first_ns = connection.count == 0 ? t : std::min(connection.first_ns, t);
        connection.last_ns = connection.count == 0 ? t : std::max(connection.last_ns, t);
        ++connection.count;
      }
      at = index.data_at + index.data_size;
    }
    chunks_.push_back(std::move(chunk));
  }
  // Record time, then the file's order: that of the writer, for messages of one instant.
  std::sort(entries_.begin(), entries_.end(), [&](const Entry& a, const Entry& b) {
    if (a.time_ns != b.time_ns) return a.time_ns < b.time_ns;
    const Chunk &ca = chunks_[a.chunk], &cb = chunks_[b.chunk];
    if (ca.at != cb.at) return ca.at < cb.at;
    if (a.chunk != b.chunk) return a.chunk < b.chunk;
    return ca.offsets[a.slot] < cb.offsets[b.slot];
  });
  return Status::ok();
}

BagReader::Query BagReader::query(const std::vector<std::string>& topics, std::uint64_t begin_ns, std::uint64_t end_ns) const {
  Query q;
  q.wanted_.resize(connections_.size());
  for (std::size_t i = 0; i < connections_.size(); ++i)
    q.wanted_[i] = std::find(topics.begin(), topics.end(), connections_[i].topic) != topics.end();
  const auto by_time = [](const Entry& e, std::uint64_t t) { return e.time_ns < t; };
  q.next_ = static_cast<std::size_t>(std::lower_bound(entries_.begin(), entries_.end(), begin_ns, by_time) - entries_.begin());
  q.end_ = static_cast<std::size_t>(
      std::upper_bound(entries_.begin(), entries_.end(), end_ns, [](std::uint64_t t, const Entry& e) { return t < e.time_ns; }) -
      entries_.begin());
  q.end_ = std::max(q.end_, q.next_);
  for (std::size_t i = q.next_; i < q.end_; ++i) q.size_ += q.wanted_[entries_[i].connection];
  return q;
}

Status BagReader::next(Query& q, MessageView& message) {
  while (q.next_ < q.end_ && !q.wanted_[entries_[q.next_].connection]) ++q.next_;
  if (q.next_ == q.end_) return Status::error(Status::Code::kEndOfStream, path_ + ": no more messages");
  const Entry& e = entries_[q.next_++];
  if (Status s = load_chunk(e.chunk); !s) return s;
  const Loaded& loaded = cache_[current_];
  message.connection = &connections_[e.connection];
  message.time_ns = e.time_ns;
  message.data = loaded.bytes.bytes.get() + loaded.located[e.slot].data_at;
  message.size = loaded.located[e.slot].size;
  return Status::ok();
}

Status BagReader::load_chunk(std::uint32_t chunk) {
  ++clock_;
  if (!cache_.empty() && cache_[current_].chunk == chunk) {
    cache_[current_].used = clock_;
    return Status::ok();
  }
  for (std::size_t i = 0; i < cache_.size(); ++i) {
    if (cache_[i].chunk != chunk) continue;
    current_ = i;
    cache_[i].used = clock_;
    return Status::ok();
  }
  // The least recently read out until this one fits; the last one out lends its buffer.
  const std::size_t need = in_pages(chunks_[chunk].uncompressed);
  while (!cache_.empty() && cached_bytes_ + need > kCacheBytes) {
    const auto oldest =
        std::min_element(cache_.begin(), cache_.end(), [](const Loaded& x, const Loaded& y) { return x.used < y.used; });
    cached_bytes_ -= in_pages(oldest->size);
    spare_ = std::move(oldest->bytes);
    cache_.erase(oldest);
  }
  Loaded loaded;
  loaded.bytes = std::move(spare_);
  Status s = decompress(chunks_[chunk], loaded);
  if (s) s = check_records(chunks_[chunk], loaded);
  if (!s) {
    spare_ = std::move(loaded.bytes);
    return s;
  }
  loaded.chunk = chunk;
  loaded.used = clock_;
  cached_bytes_ += in_pages(loaded.size);
  cache_.push_back(std::move(loaded));
  current_ = cache_.size() - 1;
  return Status::ok();
}

Status BagReader::decompress(const Chunk& chunk, Loaded& into) {
  const std::string sizes = std::to_string(chunk.compressed) + " bytes to " + std::to_string(chunk.uncompressed);
  const bool none = chunk.compression == "none";  // open() checked that its two sizes agree
  Buffer& read = none ? into.bytes : compressed_;
  read.grow(std::max<std::size_t>(chunk.compressed, 1), 0);
  if (!read_at(fd_, chunk.data_at, read.bytes.get(), chunk.compressed))
    return Status::error(Status::Code::kIoError, path_ + ": cannot read the chunk at byte " + std::to_string(chunk.at));
  if (none) {
    into.size = chunk.compressed;
    return Status::ok();
  }
  const std::uint8_t* src = compressed_.bytes.get();
  std::size_t size = 0;
  if (chunk.compression == "bz2") {
    std::string why;
    const auto grow = [&into](std::size_t n, std::size_t keep) {
      into.bytes.grow(n, keep);
      return into.bytes.bytes.get();
    };
    if (!bz2_decompress(src, chunk.compressed, chunk.uncompressed, grow, size, why))
      return malformed(chunk.at, "a bz2 chunk (" + sizes + ") does not decompress: " + why);
  } else {
    if (!lz4_) lz4_ = std::make_unique<Lz4>();
    if (lz4_->dctx == nullptr) return malformed(chunk.at, "an lz4 chunk (" + sizes + ") does not decompress: no lz4 context");
    const std::size_t room = std::size_t{chunk.uncompressed} + kLz4MaxBlock;
    into.bytes.grow(room, 0);
    // A frame with a content checksum (roslz4 always writes one: FLG bit 2) is checked here, after
    // decoding, faster than liblz4 checks it.
    const bool content_checksum = chunk.compressed >= 5 && (src[4] & 0x04) != 0;
    LZ4F_decompressOptions_t options{};
    options.stableDst = 1;  // the buffer is not touched between calls
    options.skipChecksums = content_checksum ? 1 : 0;
    std::size_t done_in = 0, rc = 0;
    for (;;) {
      std::size_t out = room - size, in = chunk.compressed - done_in;
      rc = LZ4F_decompress(lz4_->dctx, into.bytes.bytes.get() + size, &out, src + done_in, &in, &options);
      done_in += in;
      size += out;
      if (LZ4F_isError(rc) || rc == 0 || (in == 0 && out == 0)) break;  // an error, the frame's end, or no progress
    }
    if (LZ4F_isError(rc) || rc != 0) LZ4F_resetDecompressionContext(lz4_->dctx);
    if (LZ4F_isError(rc))
      return malformed(
          chunk.at, "an lz4 chunk (" + sizes + ") does not decompress: the lz4 data is corrupt (" + LZ4F_getErrorName(rc) + ")");
    if (rc != 0)
      return malformed(chunk.at, "an lz4 chunk (" + sizes + ") does not decompress: " +
                                     (size == room ? "more than the chunk claims" : "the lz4 data ends before its frame does"));
    if (kCheckLz4Checksum && content_checksum && xxh32(into.bytes.bytes.get(), size) != load<std::uint32_t>(src + done_in - 4))
      return malformed(chunk.at, "an lz4 chunk (" + sizes + ") does not decompress: its content checksum does not match");
  }
  if (size != chunk.uncompressed)
    return malformed(chunk.at, (chunk.compression == "lz4" ? "an " : "a ") + chunk.compression + " chunk claims " +
                                   std::to_string(chunk.uncompressed) + " bytes uncompressed and holds " + std::to_string(size));
  into.size = chunk.uncompressed;
  return Status::ok();
}

// As rosbag::Bag::decompressChunk and readMessageDataHeaderFromBuffer read it: from each index
// offset, records of <u32 header length><header><u32 data length>, skipping message definition
// and connection records (by their header alone), up to a message data record whose data is in
// the chunk.
Status BagReader::check_records(const Chunk& chunk, Loaded& into) const {
  const std::uint8_t* const bytes = into.bytes.bytes.get();
  const std::uint64_t size = into.size;
  const std::string in_chunk = " of the chunk (uncompressed)";
  into.located.resize(chunk.offsets.size());
  for (std::size_t slot = 0; slot < chunk.offsets.size(); ++slot) {
    std::uint64_t at = chunk.offsets[slot];
    for (;;) {
      if (at > size || size - at < 8)
        return malformed(chunk.at, "the index points at byte " + std::to_string(at) + in_chunk + ", which holds " +
                                       std::to_string(size) + " bytes");
      const std::uint32_t header_size = load<std::uint32_t>(bytes + at);
      if (header_size > size - at - 8)
        return malformed(chunk.at, "the record at byte " + std::to_string(at) + in_chunk + " claims a header of " +
                                       std::to_string(header_size) + " bytes, past the chunk's end (" + std::to_string(size) +
                                       ")");
      // Only op and conn matter here; the last of a repeated field counts, as in rosbag.
      bool has_op = false, has_id = false;
      std::uint8_t op = 0;
      std::uint32_t id = 0;
      std::string why;
      const bool parsed = parse_fields(bytes + at + 4, header_size, why, [&](std::string_view name, std::string_view value) {
        if (name == "op") {
          has_op = value.size() == 1;
          if (has_op) op = static_cast<std::uint8_t>(value[0]);
        } else if (name == "conn") {
          has_id = value.size() == 4;
          if (has_id) std::memcpy(&id, value.data(), 4);
        }
      });
      if (!parsed) return malformed(chunk.at, "the record at byte " + std::to_string(at) + in_chunk + ": " + why);
      const std::uint32_t data_size = load<std::uint32_t>(bytes + at + 4 + header_size);
      const std::uint64_t data_at = at + 8 + header_size;
      if (!has_op) return malformed(chunk.at, "the record at byte " + std::to_string(at) + in_chunk + " has no op");
      if (op == kMessageDefinition || op == kConnection) {  // rosbag steps over their header only
        at = data_at;
        continue;
      }
      if (op != kMessageData || !has_id)
        return malformed(chunk.at, "the index points at byte " + std::to_string(at) + in_chunk + ", a record of op " +
                                       std::to_string(op) + ", not a message");
      if (data_size > size - data_at)
        return malformed(chunk.at, "the message at byte " + std::to_string(at) + in_chunk + " claims " +
                                       std::to_string(data_size) + " bytes, past the chunk's end (" + std::to_string(size) + ")");
      if (std::none_of(connections_.begin(), connections_.end(), [&](const Connection& c) { return c.id == id; }))
        return malformed(chunk.at, "the message at byte " + std::to_string(at) + in_chunk + " is on connection " +
                                       std::to_string(id) + ", which no connection record defines");
      into.located[slot] = {static_cast<std::uint32_t>(data_at), data_size};
      break;
    }
  }
  return Status::ok();
}

}  // namespace tether::ros1
