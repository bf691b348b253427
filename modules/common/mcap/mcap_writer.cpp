#include "mcap_writer.hpp"

#include <lz4frame.h>
#include <zlib.h>
#include <zstd.h>

#include <cerrno>
#include <cstring>

namespace tether::mcap {
namespace {

constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// Little-endian record content.
class Bytes {
 public:
  template <typename T>
  Bytes& put(T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // the host is little-endian (x86-64, arm64)
    data.insert(data.end(), b, b + sizeof(T));
    return *this;
  }
  Bytes& str(const std::string& s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    data.insert(data.end(), s.begin(), s.end());
    return *this;
  }
  Bytes& raw(const std::uint8_t* p, std::size_t n) {
    data.insert(data.end(), p, p + n);
    return *this;
  }
  Bytes& raw(const std::vector<std::uint8_t>& v) { return raw(v.data(), v.size()); }
  std::vector<std::uint8_t> data;
};

/// opcode, uint64 length, content.
std::vector<std::uint8_t> record(std::uint8_t opcode, const Bytes& content) {
  Bytes r;
  r.put<std::uint8_t>(opcode).put<std::uint64_t>(content.data.size()).raw(content.data);
  return std::move(r.data);
}

Bytes string_map(const std::map<std::string, std::string>& m) {
  Bytes inner;
  for (const auto& [k, v] : m) inner.str(k).str(v);
  Bytes out;
  out.put<std::uint32_t>(static_cast<std::uint32_t>(inner.data.size())).raw(inner.data);
  return out;
}

std::vector<std::uint8_t> schema_record(std::uint16_t id, const std::string& name, const std::string& encoding,
                                        const std::string& data) {
  Bytes c;
  c.put<std::uint16_t>(id).str(name).str(encoding).str(data);  // data: uint32 length and bytes
  return record(kSchema, c);
}

std::vector<std::uint8_t> channel_record(std::uint16_t id, std::uint16_t schema, const std::string& topic,
                                         const std::string& encoding, const std::map<std::string, std::string>& metadata) {
  Bytes c;
  c.put<std::uint16_t>(id).put<std::uint16_t>(schema).str(topic).str(encoding).raw(string_map(metadata).data);
  return record(kChannel, c);
}

}  // namespace

std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc) {
  return static_cast<std::uint32_t>(crc32_z(crc, data, size));
}

Writer::~Writer() {
  if (file_ != nullptr) std::fclose(file_);
}

Status Writer::emit(const std::vector<std::uint8_t>& bytes) {
  if (!status_) return status_;
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size())
    status_ = Status::error(Status::Code::kIoError,
                            path_ + ": write failed at byte " + std::to_string(offset_) + ": " + std::strerror(errno));
  data_crc_ = crc32(bytes.data(), bytes.size(), data_crc_);
  offset_ += bytes.size();
  return status_;
}

Status Writer::open(const std::string& path, const std::string& profile, Compression compression, std::size_t chunk_size) {
  path_ = path;
  compression_ = compression;
  chunk_size_ = chunk_size;
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) return status_ = Status::error(Status::Code::kIoError, path + ": cannot create: " + std::strerror(errno));
  emit(std::vector<std::uint8_t>(kMagic, kMagic + 8));
  Bytes header;
  header.str(profile).str("tether");
  return emit(record(kHeader, header));
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);
  schemas_.push_back({id, name, encoding, data});
  flush_chunk();
  emit(schema_record(id, name, encoding, data));
  return id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema, const std::string& topic, const std::string& message_encoding,
                                  const std::map<std::string, std::string>& metadata) {
  const auto id = static_cast<std::uint16_t>(channels_.size() + 1);
  channels_.push_back({id, schema, topic, message_encoding, metadata});
  flush_chunk();
  emit(channel_record(id, schema, topic, message_encoding, metadata));
  return id;
}

Status Writer::write(std::uint16_t channel, std::uint64_t time_ns, const void* data, std::size_t size) {
  if (!status_) return status_;
  if (channel == 0 || channel > channels_.size())
    return Status::error(Status::Code::kInvalidArgument, path_ + ": no channel " + std::to_string(channel));
  Bytes c;
  c.put<std::uint16_t>(channel).put<std::uint32_t>(sequences_[channel]++).put<std::uint64_t>(time_ns).put<std::uint64_t>(time_ns);
  c.raw(static_cast<const std::uint8_t*>(data), size);
  if (chunk_.empty()) chunk_start_ = chunk_end_ = time_ns;
  chunk_start_ = std::min(chunk_start_, time_ns);
  chunk_end_ = std::max(chunk_end_, time_ns);
  chunk_index_[channel].emplace_back(time_ns, chunk_.size());
  const std::vector<std::uint8_t> r = record(kMessage, c);
  chunk_.insert(chunk_.end(), r.begin(), r.end());
  if (message_count_ == 0) first_time_ = last_time_ = time_ns;
  first_time_ = std::min(first_time_, time_ns);
  last_time_ = std::max(last_time_, time_ns);
  ++message_count_;
  ++message_counts_[channel];
  if (chunk_.size() >= chunk_size_) return flush_chunk();
  return status_;
}

Status Writer::flush_chunk() {
  if (chunk_.empty() || !status_) return status_;
  std::vector<std::uint8_t> packed;
  std::string compression;
  if (compression_ == Compression::kZstd) {
    compression = "zstd";
    packed.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n = ZSTD_compress(packed.data(), packed.size(), chunk_.data(), chunk_.size(), 3);
    if (ZSTD_isError(n)) return status_ = Status::error(Status::Code::kInternal, path_ + ": zstd: " + ZSTD_getErrorName(n));
    packed.resize(n);
  } else if (compression_ == Compression::kLz4) {
    compression = "lz4";
    LZ4F_preferences_t prefs{};
    prefs.frameInfo.contentSize = chunk_.size();
    packed.resize(LZ4F_compressFrameBound(chunk_.size(), &prefs));
    const std::size_t n = LZ4F_compressFrame(packed.data(), packed.size(), chunk_.data(), chunk_.size(), &prefs);
    if (LZ4F_isError(n)) return status_ = Status::error(Status::Code::kInternal, path_ + ": lz4: " + LZ4F_getErrorName(n));
    packed.resize(n);
  } else {
    packed = chunk_;
  }
  Bytes c;
  c.put<std::uint64_t>(chunk_start_).put<std::uint64_t>(chunk_end_).put<std::uint64_t>(chunk_.size());
  c.put<std::uint32_t>(crc32(chunk_.data(), chunk_.size())).str(compression);
  c.put<std::uint64_t>(packed.size()).raw(packed);
  ChunkIndex index{};
  index.start_time = chunk_start_;
  index.end_time = chunk_end_;
  index.offset = offset_;
  const std::vector<std::uint8_t> chunk_record = record(kChunk, c);
  index.length = chunk_record.size();
  index.compressed_size = packed.size();
  index.uncompressed_size = chunk_.size();
  emit(chunk_record);
  const std::uint64_t indexes_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    Bytes m;
    m.put<std::uint16_t>(channel).put<std::uint32_t>(static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time, at] : entries) m.put<std::uint64_t>(time).put<std::uint64_t>(at);
    index.index_offsets[channel] = offset_;
    emit(record(kMessageIndex, m));
  }
  index.index_length = offset_ - indexes_start;
  chunk_indexes_.push_back(std::move(index));
  chunk_.clear();
  chunk_index_.clear();
  // A closed chunk goes to the kernel now: a killed process keeps it, and a full disk shows here.
  if (status_ && std::fflush(file_) != 0)
    status_ = Status::error(Status::Code::kIoError,
                            path_ + ": write failed at byte " + std::to_string(offset_) + ": " + std::strerror(errno));
  return status_;
}

Status Writer::close() {
  if (file_ == nullptr) return status_;
  flush_chunk();
  Bytes end;
  end.put<std::uint32_t>(data_crc_);
  emit(record(kDataEnd, end));

  // Summary: one group per record kind, then where each group is.
  const std::uint64_t summary_start = offset_;
  std::vector<std::uint8_t> summary;
  struct Group {
    std::uint8_t opcode;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](std::uint8_t opcode, const std::vector<std::vector<std::uint8_t>>& records) {
    if (records.empty()) return;
    Group g{opcode, summary_start + summary.size(), 0};
    for (const auto& r : records) summary.insert(summary.end(), r.begin(), r.end());
    g.length = summary_start + summary.size() - g.start;
    groups.push_back(g);
  };
  std::vector<std::vector<std::uint8_t>> records;
  for (const Schema& s : schemas_) records.push_back(schema_record(s.id, s.name, s.encoding, s.data));
  group(kSchema, records);
  records.clear();
  for (const Channel& c : channels_) records.push_back(channel_record(c.id, c.schema, c.topic, c.encoding, c.metadata));
  group(kChannel, records);
  Bytes stats;
  stats.put<std::uint64_t>(message_count_).put<std::uint16_t>(static_cast<std::uint16_t>(schemas_.size()));
  stats.put<std::uint32_t>(static_cast<std::uint32_t>(channels_.size())).put<std::uint32_t>(0).put<std::uint32_t>(0);
  stats.put<std::uint32_t>(static_cast<std::uint32_t>(chunk_indexes_.size()));
  stats.put<std::uint64_t>(first_time_).put<std::uint64_t>(last_time_);
  Bytes counts;
  for (const auto& [channel, n] : message_counts_) counts.put<std::uint16_t>(channel).put<std::uint64_t>(n);
  stats.put<std::uint32_t>(static_cast<std::uint32_t>(counts.data.size())).raw(counts.data);
  group(kStatistics, {record(kStatistics, stats)});
  records.clear();
  for (const ChunkIndex& i : chunk_indexes_) {
    Bytes c;
    c.put<std::uint64_t>(i.start_time).put<std::uint64_t>(i.end_time).put<std::uint64_t>(i.offset).put<std::uint64_t>(i.length);
    Bytes offsets;
    for (const auto& [channel, at] : i.index_offsets) offsets.put<std::uint16_t>(channel).put<std::uint64_t>(at);
    c.put<std::uint32_t>(static_cast<std::uint32_t>(offsets.data.size())).raw(offsets.data);
    c.put<std::uint64_t>(i.index_length)
        .str(compression_ == Compression::kZstd  ? "zstd"
             : compression_ == Compression::kLz4 ? "lz4"
                                                 : "");
    c.put<std::uint64_t>(i.compressed_size).put<std::uint64_t>(i.uncompressed_size);
    records.push_back(record(kChunkIndex, c));
  }
  group(kChunkIndex, records);
  const std::uint64_t offsets_start = summary_start + summary.size();
  for (const Group& g : groups) {
    Bytes o;
    o.put<std::uint8_t>(g.opcode).put<std::uint64_t>(g.start).put<std::uint64_t>(g.length);
    const std::vector<std::uint8_t> r = record(kSummaryOffset, o);
    summary.insert(summary.end(), r.begin(), r.end());
  }
  emit(summary);
  // The footer's CRC covers the summary section and the footer up to the CRC field itself.
  Bytes footer;
  footer.put<std::uint64_t>(summary_start).put<std::uint64_t>(offsets_start).put<std::uint32_t>(0);
  std::vector<std::uint8_t> footer_record = record(kFooter, footer);
  std::uint32_t crc = crc32(summary.data(), summary.size());
  crc = crc32(footer_record.data(), footer_record.size() - 4, crc);
  std::memcpy(footer_record.data() + footer_record.size() - 4, &crc, 4);
  emit(footer_record);
  emit(std::vector<std::uint8_t>(kMagic, kMagic + 8));
  const bool failed = std::fclose(file_) != 0;  // the buffered tail is written here: a full disk shows
  file_ = nullptr;
  if (failed && status_) status_ = Status::error(Status::Code::kIoError, path_ + ": close failed: " + std::strerror(errno));
  return status_;
}

}  // namespace tether::mcap
