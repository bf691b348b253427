#include "storage.hpp"

#include <tether/log.hpp>

#include <lz4frame.h>
#include <sqlite3.h>
#include <zstd.h>

#include <algorithm>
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
    if (sqlite3_prepare_v2(db_, "SELECT id, name, type, serialization_format FROM topics", -1, &topics, nullptr) != SQLITE_OK)
      return error("not a ROS 2 bag (no topics table)");
    int rc;
    while ((rc = sqlite3_step(topics)) == SQLITE_ROW) {
      const std::int64_t id = sqlite3_column_int64(topics, 0);
      const std::string name = text(topics, 1), type = text(topics, 2), format = text(topics, 3);
      if (format != "cdr") {
        sqlite3_finalize(topics);
        return Status::error(Status::Code::kUnsupported,
                             path_ + ": topic " + name + " is serialized as '" + format + "', not cdr");
      }
      topics_[name] = type;
      names_[id] = name;
    }
    sqlite3_finalize(topics);
    if (rc != SQLITE_DONE) return error("cannot read the topics table");
    return Status::ok();
  }

  const std::map<std::string, std::string>& topics() const override { return topics_; }

  void select(const std::vector<std::string>& topics) override {
    selected_.clear();
    for (const auto& [id, name] : names_) {
      if (std::find(topics.begin(), topics.end(), name) != topics.end()) selected_.insert(id);
    }
    if (statement_) sqlite3_finalize(statement_);
    statement_ = nullptr;
  }

  Status next(RawMessage& message) override {
    if (!statement_ && sqlite3_prepare_v2(db_, "SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id", -1,
                                          &statement_, nullptr) != SQLITE_OK)
      return error("not a ROS 2 bag (no messages table)");
    for (;;) {
      const int rc = sqlite3_step(statement_);
      if (rc == SQLITE_DONE) return Status::error(Status::Code::kEndOfStream, "end of bag");
      if (rc != SQLITE_ROW) return error("cannot read the messages table");
      const std::int64_t id = sqlite3_column_int64(statement_, 0);
      if (!selected_.count(id)) continue;
      message.topic = names_[id];
      message.log_time_ns = static_cast<std::uint64_t>(sqlite3_column_int64(statement_, 1));
      const auto* blob = static_cast<const std::uint8_t*>(sqlite3_column_blob(statement_, 2));
      const int size = sqlite3_column_bytes(statement_, 2);
      message.data.assign(blob, blob + std::max(size, 0));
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
  std::map<std::int64_t, std::string> names_;
  std::set<std::int64_t> selected_;
};

// ---- MCAP: records of <opcode u8><length u64><content>, little-endian; messages at top level or
// inside chunks. Channels come from the summary section when the file has one, else from a first
// pass over the data section.
constexpr unsigned char kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
enum Op : std::uint8_t { kHeader = 1, kFooter = 2, kSchema = 3, kChannel = 4, kMessage = 5, kChunk = 6, kDataEnd = 0x0f };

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
  void skip(std::size_t n) {
    if (need(n)) at += n;
  }
};

class McapReader final : public StorageReader {
 public:
  Status open(const std::string& path) {
    path_ = path;
    in_.open(path, std::ios::binary);
    if (!in_) return Status::error(Status::Code::kIoError, path + ": cannot open");
    in_.seekg(0, std::ios::end);
    file_size_ = static_cast<std::uint64_t>(in_.tellg());
    unsigned char magic[8];
    in_.seekg(0);
    if (!in_.read(reinterpret_cast<char*>(magic), 8) || std::memcmp(magic, kMagic, 8) != 0)
      return Status::error(Status::Code::kParseError, path + ": not an MCAP file (bad magic)");
    if (Status s = read_summary(); !s) return s;
    if (!have_summary_) {  // no summary: the channels are wherever the data section put them
      if (Status s = scan_channels(); !s) return s;
    }
    for (const auto& [id, channel] : channels_) topics_[channel.topic] = channel.type;
    in_.clear();
    in_.seekg(8);
    return Status::ok();
  }

  const std::map<std::string, std::string>& topics() const override { return topics_; }

  void select(const std::vector<std::string>& topics) override { selected_ = topics; }

  Status next(RawMessage& message) override {
    for (;;) {
      if (chunk_at_ < chunk_.size()) {  // inside a decompressed chunk
        Cursor c{chunk_.data() + chunk_at_, chunk_.size() - chunk_at_};
        const std::uint8_t op = c.read<std::uint8_t>();
        const std::uint64_t length = c.read<std::uint64_t>();
        if (!c.ok || length > c.size - c.at) return malformed("a record overruns its chunk");
        Cursor record{c.p + c.at, static_cast<std::size_t>(length)};
        chunk_at_ += c.at + length;
        bool is_message = false;
        if (Status s = handle(op, record, message, is_message); !s) return s;
        if (is_message) return Status::ok();
        continue;
      }
      std::uint8_t op = 0;
      std::uint64_t length = 0;
      if (Status s = read_record(op, length); !s) return s;
      if (op == kFooter || op == kDataEnd) return Status::error(Status::Code::kEndOfStream, "end of bag");
      if (op == kChunk) {
        if (Status s = decompress(buffer_); !s) return s;
        continue;
      }
      Cursor record{buffer_.data(), buffer_.size()};
      bool is_message = false;
      if (Status s = handle(op, record, message, is_message); !s) return s;
      if (is_message) return Status::ok();
    }
  }

 private:
  struct Channel {
    std::string topic, type;
  };

  Status malformed(const std::string& what) const {
    return Status::error(Status::Code::kParseError, path_ + ": malformed MCAP: " + what);
  }

  // Reads the record at the stream's position into buffer_.
  Status read_record(std::uint8_t& op, std::uint64_t& length) {
    unsigned char head[9];
    if (!in_.read(reinterpret_cast<char*>(head), 9)) {
      return Status::error(Status::Code::kEndOfStream, "end of bag");  // a file cut short ends where it ends
    }
    op = head[0];
    std::memcpy(&length, head + 1, 8);
    const std::uint64_t at = static_cast<std::uint64_t>(in_.tellg());
    if (length > file_size_ - at) {  // a recording that was not closed ends inside its last record
      if (!warned_truncated_) {
        spdlog::warn("{}: the file ends inside a record (a recording cut short): read up to byte {}", path_, at - 9);
        warned_truncated_ = true;
      }
      return Status::error(Status::Code::kEndOfStream, "end of bag");
    }
    buffer_.resize(static_cast<std::size_t>(length));
    if (length > 0 && !in_.read(reinterpret_cast<char*>(buffer_.data()), static_cast<std::streamsize>(length)))
      return malformed("cannot read a record");
    return Status::ok();
  }

  Status handle(std::uint8_t op, Cursor& record, RawMessage& message, bool& is_message) {
    if (op == kSchema) {
      const std::uint16_t id = record.read<std::uint16_t>();
      schemas_[id] = record.string();
      if (!record.ok) return malformed("a schema record is cut short");
    } else if (op == kChannel) {
      const std::uint16_t id = record.read<std::uint16_t>();
      const std::uint16_t schema = record.read<std::uint16_t>();
      Channel channel;
      channel.topic = record.string();
      const std::string encoding = record.string();
      if (!record.ok) return malformed("a channel record is cut short");
      channel.type = schemas_.count(schema) ? schemas_[schema] : "";
      if (encoding != "cdr") channel.type += " (" + encoding + ")";
      channels_[id] = channel;
    } else if (op == kMessage) {
      const std::uint16_t channel = record.read<std::uint16_t>();
      record.read<std::uint32_t>();  // sequence
      const std::uint64_t log_time = record.read<std::uint64_t>();
      record.read<std::uint64_t>();  // publish time
      if (!record.ok) return malformed("a message record is cut short");
      const auto it = channels_.find(channel);
      if (it == channels_.end())
        return malformed("a message on channel " + std::to_string(channel) + ", which no record defines");
      if (std::find(selected_.begin(), selected_.end(), it->second.topic) == selected_.end()) return Status::ok();
      message.topic = it->second.topic;
      message.log_time_ns = log_time;
      message.data.assign(record.p + record.at, record.p + record.size);
      is_message = true;
    }
    return Status::ok();
  }

  // buffer_ holds a chunk record: its records go to chunk_.
  Status decompress(const std::vector<std::uint8_t>& content) {
    Cursor c{content.data(), content.size()};
    c.read<std::uint64_t>();  // message start time
    c.read<std::uint64_t>();  // message end time
    const std::uint64_t uncompressed = c.read<std::uint64_t>();
    c.read<std::uint32_t>();  // crc
    const std::string compression = c.string();
    const std::uint64_t compressed = c.read<std::uint64_t>();
    if (!c.ok || compressed > c.size - c.at) return malformed("a chunk header is cut short");
    // Writers make chunks of a few MiB (rosbag2: 4 MiB by default); a claim of more than 1 GiB is a
    // corrupt header, not something to allocate.
    if (uncompressed > (std::uint64_t{1} << 30))
      return malformed("a chunk claims " + std::to_string(uncompressed) + " bytes uncompressed");
    const std::uint8_t* src = c.p + c.at;
    chunk_.resize(static_cast<std::size_t>(uncompressed));
    chunk_at_ = 0;
    if (compression.empty()) {
      if (compressed != uncompressed) return malformed("an uncompressed chunk whose sizes disagree");
      std::memcpy(chunk_.data(), src, compressed);
    } else if (compression == "zstd") {
      const std::size_t n = ZSTD_decompress(chunk_.data(), chunk_.size(), src, compressed);
      if (ZSTD_isError(n) || n != uncompressed)
        return malformed(std::string("a zstd chunk does not decompress: ") + (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "size"));
    } else if (compression == "lz4") {
      LZ4F_dctx* dctx = nullptr;
      if (LZ4F_isError(LZ4F_createDecompressionContext(&dctx, LZ4F_VERSION))) return malformed("no lz4 context");
      std::size_t out = chunk_.size(), in = compressed, done_out = 0, done_in = 0;
      std::size_t rc = 1;
      while (rc != 0 && done_in < compressed) {
        out = chunk_.size() - done_out;
        in = compressed - done_in;
        rc = LZ4F_decompress(dctx, chunk_.data() + done_out, &out, src + done_in, &in, nullptr);
        if (LZ4F_isError(rc)) break;
        done_out += out;
        done_in += in;
        if (out == 0 && in == 0) break;
      }
      LZ4F_freeDecompressionContext(dctx);
      if (LZ4F_isError(rc) || done_out != uncompressed)
        return malformed(std::string("an lz4 chunk does not decompress: ") + (LZ4F_isError(rc) ? LZ4F_getErrorName(rc) : "size"));
    } else {
      return Status::error(Status::Code::kUnsupported,
                           path_ + ": chunk compression '" + compression + "' (zstd and lz4 are read)");
    }
    return Status::ok();
  }

  // The footer (the last record before the closing magic) points at the summary section.
  Status read_summary() {
    constexpr std::uint64_t kFooterRecord = 1 + 8 + 20;
    if (file_size_ < 8 + kFooterRecord + 8) return Status::ok();  // cut short: no footer
    in_.seekg(static_cast<std::streamoff>(file_size_ - 8 - kFooterRecord));
    unsigned char footer[kFooterRecord + 8];
    if (!in_.read(reinterpret_cast<char*>(footer), sizeof(footer)) || footer[0] != kFooter ||
        std::memcmp(footer + kFooterRecord, kMagic, 8) != 0) {
      in_.clear();
      return Status::ok();  // no footer (a recording that was not closed): scan instead
    }
    std::uint64_t summary_start = 0;
    std::memcpy(&summary_start, footer + 9, 8);
    if (summary_start == 0 || summary_start >= file_size_) return Status::ok();
    in_.seekg(static_cast<std::streamoff>(summary_start));
    for (;;) {
      std::uint8_t op = 0;
      std::uint64_t length = 0;
      if (Status s = read_record(op, length); !s) {
        if (s.code() == Status::Code::kEndOfStream) break;
        return s;
      }
      if (op == kFooter) break;
      Cursor record{buffer_.data(), buffer_.size()};
      RawMessage unused;
      bool is_message = false;
      if (op == kSchema || op == kChannel) {
        if (Status s = handle(op, record, unused, is_message); !s) return s;
      }
    }
    have_summary_ = !channels_.empty();
    return Status::ok();
  }

  Status scan_channels() {
    in_.clear();
    in_.seekg(8);
    const std::vector<std::string> none;
    selected_ = none;
    RawMessage unused;
    for (;;) {
      const Status s = next(unused);
      if (s.code() == Status::Code::kEndOfStream) break;
      if (!s) return s;
    }
    chunk_.clear();
    chunk_at_ = 0;
    return Status::ok();
  }

  std::string path_;
  std::ifstream in_;
  std::uint64_t file_size_ = 0;
  bool have_summary_ = false;
  bool warned_truncated_ = false;
  std::vector<std::uint8_t> buffer_, chunk_;
  std::size_t chunk_at_ = 0;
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
  return Status::error(Status::Code::kParseError, path + ": neither an MCAP file nor an SQLite 3 database");
}

}  // namespace tether::ros2
