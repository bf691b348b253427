#include "storage.hpp"

#include <tether/log.hpp>
#include <tether/recording_file.hpp>

#include <lz4frame.h>
#include <sqlite3.h>
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_decompressBound
#include <zlib.h>
#include <zstd.h>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <set>

namespace tether::ros2 {
namespace {

// ---- SQLite 3: tables topics(id, name, type, serialization_format, ...) and
// messages(id, topic_id, timestamp, data), read in timestamp order.
class SqliteReader final : public StorageReader {
 public:
  ~SqliteReader() override {
    if (statement_) sqlite3_finalize(statement_);
    if (db_) sqlite3_close(db_);
  }

  Status open(const std::string& path) {
    path_ = path;
    if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) return error("cannot open as SQLite");
    sqlite3_stmt* topics = nullptr;
    if (sqlite3_prepare_v2(db_, "SELECT id, name, type, serialization_format FROM topics ORDER BY id", -1, &topics, nullptr) !=
        SQLITE_OK)
      return error("cannot read the topics table (a ROS 2 bag has one)");
    int rc;
    while ((rc = sqlite3_step(topics)) == SQLITE_ROW) {
      const std::int64_t id = sqlite3_column_int64(topics, 0);
      const std::string name = text(topics, 1), type = text(topics, 2), format = text(topics, 3);
      if (format != "cdr") {
        sqlite3_finalize(topics);
        return Status::error(Status::Code::kUnsupported,
                             path_ + ": topic " + name + " is serialized as '" + format + "', not cdr");
      }
      topics_.emplace(name, type);  // the first row's type
      names_[id] = {name, type};
    }
    sqlite3_finalize(topics);
    if (rc != SQLITE_DONE) return error("cannot read the topics table");
    return Status::ok();
  }

  const std::map<std::string, std::string>& topics() const override { return topics_; }

  void select(const std::vector<std::string>& topics) override {
    selected_.clear();
    for (const auto& [id, topic] : names_) {
      if (std::find(topics.begin(), topics.end(), topic.first) != topics.end()) selected_.insert(id);
    }
    if (statement_) sqlite3_finalize(statement_);
    statement_ = nullptr;
  }

  Status next(RawMessage& message) override {
    if (!statement_ && sqlite3_prepare_v2(db_, "SELECT topic_id, timestamp, data, id FROM messages ORDER BY timestamp, id", -1,
                                          &statement_, nullptr) != SQLITE_OK)
      return error("cannot read the messages table (a ROS 2 bag has one)");
    for (;;) {
      const int rc = sqlite3_step(statement_);
      if (rc == SQLITE_DONE) return Status::error(Status::Code::kEndOfStream, "end of bag");
      if (rc != SQLITE_ROW)
        return error(row_ < 0 ? "cannot read the messages table"
                              : "cannot read the messages table after row id " + std::to_string(row_));
      row_ = sqlite3_column_int64(statement_, 3);
      const std::int64_t id = sqlite3_column_int64(statement_, 0);
      if (!selected_.count(id)) continue;
      const std::int64_t timestamp = sqlite3_column_int64(statement_, 1);
      if (timestamp < 0)
        return Status::error(Status::Code::kParseError, path_ + ": messages row id " + std::to_string(row_) + " (" +
                                                            names_[id].first + ") has a negative timestamp");
      message.topic = names_[id].first;
      message.type = names_[id].second;
      message.log_time_ns = static_cast<std::uint64_t>(timestamp);
      const auto* blob = static_cast<const std::uint8_t*>(sqlite3_column_blob(statement_, 2));
      const int size = sqlite3_column_bytes(statement_, 2);
      message.data = blob;  // valid until the next step
      message.size = static_cast<std::size_t>(std::max(size, 0));
      return Status::ok();
    }
  }

 private:
  static std::string text(sqlite3_stmt* s, int column) {
    const unsigned char* t = sqlite3_column_text(s, column);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
  Status error(const std::string& what) const {
    return Status::error(Status::Code::kParseError, path_ + ": " + what + (db_ ? std::string(": ") + sqlite3_errmsg(db_) : ""));
  }

  std::string path_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* statement_ = nullptr;
  std::map<std::string, std::string> topics_;
  std::map<std::int64_t, std::pair<std::string, std::string>> names_;  ///< id -> topic, type
  std::set<std::int64_t> selected_;
  std::int64_t row_ = -1;  ///< the id of the last row read
};

// ---- MCAP: records of <opcode u8><length u64><content>, little-endian; messages at top level or
// inside chunks. Channels come from the summary section when the file has one, else from a first
// pass over the data section. Every error names the byte offset of the record it is about.
constexpr unsigned char kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
enum Op : std::uint8_t { kHeader = 1, kFooter = 2, kSchema = 3, kChannel = 4, kMessage = 5, kChunk = 6, kDataEnd = 0x0f };
constexpr std::uint64_t kRecordHead = 1 + 8;               // opcode and length
constexpr std::uint64_t kFooterRecord = kRecordHead + 20;  // summary_start, summary_offset_start, summary_crc
// Writers make chunks of a few MiB (rosbag2: 4 MiB by default); a claim of more than 1 GiB is a
// corrupt header, not something to allocate.
constexpr std::uint64_t kMaxChunk = std::uint64_t{1} << 30;
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
constexpr bool kCheckCrc = false;  // a fuzzer cannot forge CRCs: without them it reaches the records behind them
#else
constexpr bool kCheckCrc = true;
#endif

/// Bounds-checked little-endian reads over one record's content.
struct Cursor {
  const std::uint8_t* p;
  std::size_t size;
  std::size_t at = 0;
  bool ok = true;

  bool need(std::size_t n) {
    if (!ok || n > size - at) ok = false;
    return ok;
  }
  template <typename T>
  T read() {
    T v{};
    if (!need(sizeof(T))) return v;
    std::memcpy(&v, p + at, sizeof(T));
    at += sizeof(T);
    return v;
  }
  std::string string() {
    const std::uint32_t n = read<std::uint32_t>();
    if (!need(n)) return {};
    std::string s(reinterpret_cast<const char*>(p + at), n);
    at += n;
    return s;
  }
};

// CRC-32 (ISO-HDLC), which MCAP's chunks carry for their uncompressed records. zlib's computes it
// several bytes at a time (a byte-wise table was a third of reading an uncompressed MCAP), at
// about 4 GB/s here, 13 % of reading a zstd MCAP. On x86-64 with carry-less multiplication
// (PCLMULQDQ, every such CPU since 2010) the message is folded 64 bytes at a time instead, as
// Intel's "Fast CRC Computation for Generic Polynomials Using PCLMULQDQ" (2009) describes: four
// 128-bit lanes, each multiplied by x^(512+-32) mod P and added to the next 64 bytes, then
// folded into one by x^(128+-32) mod P; the 16 bytes left and the tail (under 16 bytes) are
// zlib's. 10.9 GB/s measured, the same CRC as zlib's on 2000 random messages (tests/rosbag2).
#if defined(__x86_64__)
__attribute__((target("pclmul,sse4.1"))) inline __m128i fold(__m128i x, __m128i k, __m128i next) {
  return _mm_xor_si128(_mm_xor_si128(_mm_clmulepi64_si128(x, k, 0x00), _mm_clmulepi64_si128(x, k, 0x11)), next);
}

__attribute__((target("pclmul,sse4.1"))) std::uint32_t crc32_folded(std::uint32_t crc, const std::uint8_t* p, std::size_t n) {
  // The constants are x^k mod P(x) for the bit-reflected polynomial 0xEDB88320, shifted by one.
  const __m128i by_four = _mm_set_epi64x(0x1c6e41596, 0x154442bd4);  // x^(512-32), x^(512+32)
  const __m128i by_one = _mm_set_epi64x(0x0ccaa009e, 0x1751997d0);   // x^(128-32), x^(128+32)
  const auto load16 = [](const std::uint8_t* q) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(q)); };
  __m128i x0 = _mm_xor_si128(load16(p), _mm_cvtsi32_si128(static_cast<int>(~crc)));
  __m128i x1 = load16(p + 16), x2 = load16(p + 32), x3 = load16(p + 48);
  for (p += 64, n -= 64; n >= 64; p += 64, n -= 64) {
    x0 = fold(x0, by_four, load16(p));
    x1 = fold(x1, by_four, load16(p + 16));
    x2 = fold(x2, by_four, load16(p + 32));
    x3 = fold(x3, by_four, load16(p + 48));
  }
  __m128i x = fold(fold(fold(x0, by_one, x1), by_one, x2), by_one, x3);
  for (; n >= 16; p += 16, n -= 16) x = fold(x, by_one, load16(p));
  // What is left has the message's CRC: the 16 bytes, then the tail, with zlib's (whose initial
  // and final inversions are the ones the first lane's ~crc and this result need).
  std::uint8_t rest[32];
  _mm_storeu_si128(reinterpret_cast<__m128i*>(rest), x);
  std::memcpy(rest + 16, p, n);
  return static_cast<std::uint32_t>(crc32_z(0xFFFFFFFFul, rest, 16 + n));
}
#endif

}  // namespace

std::uint32_t crc32(std::uint32_t crc, const std::uint8_t* data, std::size_t size) {
#if defined(__x86_64__)
  static const bool pclmul = __builtin_cpu_supports("pclmul") && __builtin_cpu_supports("sse4.1");
  if (pclmul && size >= 64) return crc32_folded(crc, data, size);
#endif
  return static_cast<std::uint32_t>(crc32_z(crc, data, size));
}

namespace {

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) { return ros2::crc32(0, data, size); }

class McapReader final : public StorageReader {
 public:
  Status open(const std::string& path) {
    path_ = path;
    auto opened = RecordingFile::open(path);
    if (!opened) return opened.status();
    file_ = std::move(*opened);
    file_size_ = file_.size();
    std::uint8_t magic[8];
    if (file_size_ < 8 || !file_.read(0, 8, magic) || std::memcmp(magic, kMagic, 8) != 0)
      return Status::error(Status::Code::kParseError, path + ": not an MCAP file (bad magic at byte 0)");
    data_end_ = file_size_;
    if (Status s = read_summary(); !s) return s;
    if (!have_summary_) {  // no summary: the channels are wherever the data section put them
      if (Status s = scan_channels(); !s) return s;
    }
    for (const auto& [id, channel] : channels_) topics_.emplace(channel.topic, channel.type);  // the first channel's type
    at_ = 8;
    return Status::ok();
  }

  const std::map<std::string, std::string>& topics() const override { return topics_; }

  void select(const std::vector<std::string>& topics) override { selected_ = topics; }

  Status next(RawMessage& message) override {
    for (;;) {
      if (chunk_at_ < chunk_size_) {  // inside a chunk
        Cursor c{chunk_ + chunk_at_, chunk_size_ - chunk_at_};
        const std::uint8_t op = c.read<std::uint8_t>();
        const std::uint64_t length = c.read<std::uint64_t>();
        if (!c.ok || length > c.size - c.at)
          return malformed(chunk_start_, "a record at byte " + std::to_string(chunk_at_) + " of the uncompressed chunk claims " +
                                             std::to_string(length) + " bytes, past the chunk's end (" +
                                             std::to_string(chunk_size_) + ")");
        Cursor record{c.p + c.at, static_cast<std::size_t>(length)};
        chunk_at_ += c.at + length;
        bool is_message = false;
        if (Status s = handle(op, record, chunk_start_, message, is_message); !s) return s;
        if (is_message) return Status::ok();
        continue;
      }
      std::uint8_t op = 0;
      std::uint64_t length = 0;
      if (Status s = read_record(op, length, data_end_, /*in_summary=*/false); !s) return s;
      if (op == kFooter || op == kDataEnd) return Status::error(Status::Code::kEndOfStream, "end of bag");
      if (op == kChunk) {
        if (Status s = open_chunk(record_); !s) return s;
        continue;
      }
      Cursor record = record_;
      bool is_message = false;
      if (Status s = handle(op, record, record_at_, message, is_message); !s) return s;
      if (is_message) return Status::ok();
    }
  }

 private:
  struct Channel {
    std::string topic, type;
  };

  Status malformed(std::uint64_t at, const std::string& what) const {
    return Status::error(Status::Code::kParseError, path_ + ": malformed MCAP at byte " + std::to_string(at) + ": " + what);
  }

  // Takes the record at at_ into record_ (record_at_: where it starts) and moves at_ past it. `end`
  // is where its section ends. A record that runs past the end of a file that has no footer is where
  // a recording that was not closed stops: the end of the stream, with a warning. Anywhere else it
  // is a length that lies.
  Status read_record(std::uint8_t& op, std::uint64_t& length, std::uint64_t end, bool in_summary) {
    record_at_ = at_;
    if (record_at_ >= end) return Status::error(Status::Code::kEndOfStream, "end of bag");
    if (end - record_at_ < kRecordHead) {
      if (in_summary || have_footer_)
        return malformed(record_at_, "the section ends at byte " + std::to_string(end) + ", inside a record's opcode and length");
      return Status::error(Status::Code::kEndOfStream, "end of bag");  // a file cut short ends where it ends
    }
    std::uint8_t head[kRecordHead];
    if (Status s = file_.read(record_at_, kRecordHead, head); !s) return s;
    op = head[0];
    std::memcpy(&length, head + 1, 8);
    const std::uint64_t at = record_at_ + kRecordHead;
    if (at > end || length > end - at) {
      if (in_summary || have_footer_)
        return malformed(record_at_, "a record (opcode " + std::to_string(op) + ") claims " + std::to_string(length) +
                                         " bytes, past the end of its section at byte " + std::to_string(end));
      if (!warned_truncated_) {  // a recording that was not closed ends inside its last record
        spdlog::warn("{}: the file ends inside a record (a recording cut short): read up to byte {}", path_, record_at_);
        warned_truncated_ = true;
      }
      return Status::error(Status::Code::kEndOfStream, "end of bag");
    }
    if (Status s = file_.read(at, static_cast<std::size_t>(length), buffer_); !s) return s;
    record_ = Cursor{buffer_.data(), buffer_.size()};
    at_ = at + length;
    return Status::ok();
  }

  // `at`: the byte offset named in errors (the record's, or its chunk's).
  Status handle(std::uint8_t op, Cursor& record, std::uint64_t at, RawMessage& message, bool& is_message) {
    if (op == kSchema) {
      const std::uint16_t id = record.read<std::uint16_t>();
      const std::string name = record.string();
      if (!record.ok) return malformed(at, "a schema record is cut short");
      if (id == 0) return malformed(at, "a schema record with id 0 (reserved for none)");
      schemas_[id] = name;
    } else if (op == kChannel) {
      const std::uint16_t id = record.read<std::uint16_t>();
      const std::uint16_t schema = record.read<std::uint16_t>();
      Channel channel;
      channel.topic = record.string();
      const std::string encoding = record.string();
      if (!record.ok) return malformed(at, "a channel record is cut short");
      const auto known = schemas_.find(schema);
      if (schema != 0 && known == schemas_.end())
        return malformed(at, "channel " + std::to_string(id) + " (" + channel.topic + ") names schema " + std::to_string(schema) +
                                 ", which no record before it defines");
      channel.type = known != schemas_.end() ? known->second : "";
      if (encoding != "cdr") channel.type += " (" + encoding + ")";
      channels_[id] = channel;
    } else if (op == kMessage) {
      const std::uint16_t channel = record.read<std::uint16_t>();
      record.read<std::uint32_t>();  // sequence
      const std::uint64_t log_time = record.read<std::uint64_t>();
      record.read<std::uint64_t>();  // publish time
      if (!record.ok) return malformed(at, "a message record is cut short");
      const auto it = channels_.find(channel);
      if (it == channels_.end())
        return malformed(at, "a message on channel " + std::to_string(channel) + ", which no record defines");
      if (std::find(selected_.begin(), selected_.end(), it->second.topic) == selected_.end()) return Status::ok();
      message.topic = it->second.topic;
      message.type = it->second.type;
      message.log_time_ns = log_time;
      message.data = record.p + record.at;
      message.size = record.size - record.at;
      is_message = true;
    }
    return Status::ok();
  }

  // `c`: the chunk record at record_at_, in buffer_. Its records are read from chunk_ on: in place
  // when it is not compressed, else from decompressed_.
  Status open_chunk(Cursor c) {
    chunk_start_ = record_at_;
    c.read<std::uint64_t>();  // message start time
    c.read<std::uint64_t>();  // message end time
    const std::uint64_t uncompressed = c.read<std::uint64_t>();
    const std::uint32_t crc = c.read<std::uint32_t>();
    const std::string compression = c.string();
    const std::uint64_t compressed = c.read<std::uint64_t>();
    if (!c.ok || compressed > c.size - c.at)
      return malformed(chunk_start_, "a chunk header is cut short or claims more compressed bytes (" +
                                         std::to_string(compressed) + ") than the record holds");
    if (uncompressed > kMaxChunk)
      return malformed(chunk_start_, "a chunk claims " + std::to_string(uncompressed) + " bytes uncompressed");
    const std::uint8_t* src = c.p + c.at;
    const std::string sizes = std::to_string(compressed) + " bytes to " + std::to_string(uncompressed);
    chunk_size_ = 0;
    chunk_at_ = 0;
    if (compression.empty()) {
      if (compressed != uncompressed) return malformed(chunk_start_, "an uncompressed chunk of " + sizes);
      chunk_ = src;
    } else if (compression == "zstd") {
      // The frames' own sizes bound what they can hold: a lying header is caught before allocating.
      const unsigned long long bound = ZSTD_decompressBound(src, compressed);
      if (bound == ZSTD_CONTENTSIZE_ERROR) return malformed(chunk_start_, "a zstd chunk that is not zstd frames");
      if (bound < uncompressed) return malformed(chunk_start_, "a zstd chunk of " + sizes + ", more than its frames hold");
      chunk_ = decompressed_.reset(static_cast<std::size_t>(uncompressed));
      if (!zstd_) zstd_.reset(ZSTD_createDCtx());  // one context for every chunk: a new one per chunk is pages to fault in
      if (!zstd_) return malformed(chunk_start_, "no zstd context (out of memory)");
      const std::size_t n = ZSTD_decompressDCtx(zstd_.get(), decompressed_.data(), decompressed_.size(), src, compressed);
      if (ZSTD_isError(n) || n != uncompressed)
        return malformed(chunk_start_,
                         std::string("a zstd chunk does not decompress: ") +
                             (ZSTD_isError(n) ? ZSTD_getErrorName(n)
                                              : "it holds " + std::to_string(n) + " bytes, not " + std::to_string(uncompressed)));
    } else if (compression == "lz4") {
      // An LZ4 block expands at most about 255 times.
      if (uncompressed > 256 * compressed + 4096)
        return malformed(chunk_start_, "an lz4 chunk of " + sizes + ", more than lz4 expands to");
      chunk_ = decompressed_.reset(static_cast<std::size_t>(uncompressed));
      if (Status s = lz4_frame(src, static_cast<std::size_t>(compressed)); !s) return s;
    } else {
      return Status::error(Status::Code::kUnsupported, path_ + ": the chunk at byte " + std::to_string(chunk_start_) +
                                                           " is compressed with '" + compression + "' (zstd and lz4 are read)");
    }
    if (kCheckCrc && crc != 0 && crc32(chunk_, static_cast<std::size_t>(uncompressed)) != crc)  // 0: not computed
      return malformed(chunk_start_, "a chunk whose records do not match its CRC");
    chunk_size_ = static_cast<std::size_t>(uncompressed);  // only a chunk that checks out is read
    return Status::ok();
  }

  Status lz4_frame(const std::uint8_t* src, std::size_t compressed) {
    LZ4F_dctx* dctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&dctx, LZ4F_VERSION))) return malformed(chunk_start_, "no lz4 context");
    std::size_t done_out = 0, done_in = 0;
    std::size_t rc = 1;
    while (rc != 0 && done_in < compressed) {
      std::size_t out = decompressed_.size() - done_out, in = compressed - done_in;
      rc = LZ4F_decompress(dctx, decompressed_.data() + done_out, &out, src + done_in, &in, nullptr);
      if (LZ4F_isError(rc)) break;
      done_out += out;
      done_in += in;
      if (out == 0 && in == 0) break;
    }
    LZ4F_freeDecompressionContext(dctx);
    if (LZ4F_isError(rc))
      return malformed(chunk_start_, std::string("an lz4 chunk does not decompress: ") + LZ4F_getErrorName(rc));
    if (rc != 0 || done_out != decompressed_.size())
      return malformed(chunk_start_, "an lz4 chunk does not decompress: it holds " + std::to_string(done_out) + " bytes of the " +
                                         std::to_string(decompressed_.size()) + " it claims");
    return Status::ok();
  }

  // The footer (the last record before the closing magic) points at the summary section. A file
  // without one (a recording that was not closed) is read by a scan; one with a footer whose
  // offsets lie is an error.
  Status read_summary() {
    if (file_size_ < 8 + kFooterRecord + 8) return Status::ok();  // cut short: no footer
    const std::uint64_t footer_at = file_size_ - 8 - kFooterRecord;
    std::uint8_t footer[kFooterRecord + 8];
    if (Status s = file_.read(footer_at, sizeof(footer), footer); !s) return s;
    if (footer[0] != kFooter || std::memcmp(footer + kFooterRecord, kMagic, 8) != 0) {
      return Status::ok();  // no footer (a recording that was not closed): scan instead
    }
    std::uint64_t footer_length = 0, summary_start = 0;
    std::memcpy(&footer_length, footer + 1, 8);
    std::memcpy(&summary_start, footer + kRecordHead, 8);
    if (footer_length != kFooterRecord - kRecordHead)
      return malformed(footer_at, "the footer claims " + std::to_string(footer_length) + " bytes, not 20");
    have_footer_ = true;
    data_end_ = footer_at;
    if (summary_start == 0) return Status::ok();  // no summary section
    if (summary_start < 8 || summary_start > footer_at)
      return malformed(footer_at, "the footer puts the summary section at byte " + std::to_string(summary_start) +
                                      ", outside the data before the footer (bytes 8 to " + std::to_string(footer_at) + ")");
    data_end_ = summary_start;
    at_ = summary_start;
    while (at_ < footer_at) {
      std::uint8_t op = 0;
      std::uint64_t length = 0;
      if (Status s = read_record(op, length, footer_at, /*in_summary=*/true); !s) return s;
      Cursor record = record_;
      RawMessage unused;
      bool is_message = false;
      if (op == kSchema || op == kChannel) {
        if (Status s = handle(op, record, record_at_, unused, is_message); !s) return s;
      }
    }
    have_summary_ = !channels_.empty();
    return Status::ok();
  }

  Status scan_channels() {
    at_ = 8;
    const std::vector<std::string> none;
    selected_ = none;
    RawMessage unused;
    for (;;) {
      const Status s = next(unused);
      if (s.code() == Status::Code::kEndOfStream) break;
      if (!s) return s;
    }
    chunk_size_ = 0;
    chunk_at_ = 0;
    return Status::ok();
  }

  std::string path_;
  RecordingFile file_;
  std::uint64_t file_size_ = 0;
  std::uint64_t at_ = 0;           ///< where the next record starts
  std::uint64_t data_end_ = 0;     ///< where the data section ends (the summary, the footer or the file's end)
  std::uint64_t record_at_ = 0;    ///< the byte offset of the last record read from the file
  std::uint64_t chunk_start_ = 0;  ///< the byte offset of the chunk being read
  bool have_footer_ = false;
  bool have_summary_ = false;
  bool warned_truncated_ = false;
  ByteBuffer buffer_;                    ///< the last record read from the file
  Cursor record_{nullptr, 0};            ///< its content
  const std::uint8_t* chunk_ = nullptr;  ///< the records of the chunk being read: in buffer_ or in decompressed_
  std::size_t chunk_size_ = 0, chunk_at_ = 0;
  ByteBuffer decompressed_;
  struct FreeZstd {
    void operator()(ZSTD_DCtx* c) const { ZSTD_freeDCtx(c); }
  };
  std::unique_ptr<ZSTD_DCtx, FreeZstd> zstd_;
  std::map<std::uint16_t, std::string> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  std::map<std::string, std::string> topics_;
  std::vector<std::string> selected_;
};

}  // namespace

Result<std::unique_ptr<StorageReader>> open_storage(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::error(Status::Code::kNotFound, path + ": cannot open");
  char head[16] = {};
  in.read(head, sizeof(head));
  if (std::memcmp(head, kMagic, 8) == 0) {
    auto reader = std::make_unique<McapReader>();
    if (Status s = reader->open(path); !s) return s;
    return std::unique_ptr<StorageReader>(std::move(reader));
  }
  if (std::memcmp(head, "SQLite format 3", 16) == 0) {
    auto reader = std::make_unique<SqliteReader>();
    if (Status s = reader->open(path); !s) return s;
    return std::unique_ptr<StorageReader>(std::move(reader));
  }
  // Named for one, it is that one broken.
  const auto ends_with = [&](const std::string& ext) {
    return path.size() >= ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0;
  };
  if (ends_with(".mcap")) return Status::error(Status::Code::kParseError, path + ": not an MCAP file (bad magic at byte 0)");
  if (ends_with(".db3"))
    return Status::error(Status::Code::kParseError, path + ": not an SQLite 3 database (bad header at byte 0)");
  return Status::error(Status::Code::kParseError, path + ": neither an MCAP file nor an SQLite 3 database");
}

}  // namespace tether::ros2
