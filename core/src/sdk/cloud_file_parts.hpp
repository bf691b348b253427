// The point-cloud readers' shared parts (io_cloud.cpp: PCD; io_ply.cpp: PLY and KITTI .bin):
// header counts that cannot wrap, scalar decoding, and the cloud assembled from file fields.
// Not installed.
#pragma once

#include <tether/io.hpp>
#include <tether/recording_file.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tether::cloud_file {

inline Status parse_error(const std::string& path, const std::string& reason) {
  return Status::error(Status::Code::kParseError, path + ": " + reason);
}

inline Status parse_error(const std::string& path, int line, const std::string& reason) {
  return Status::error(Status::Code::kParseError, path + ":" + std::to_string(line) + ": " + reason);
}

// A count of a header (PCD WIDTH, HEIGHT, POINTS; PLY element sizes): digits only. std::stoul
// and stream extraction accept "-5" and wrap it to 2^64 - 5.
inline std::optional<std::size_t> parse_count(const std::string& text) {
  if (text.empty() || text.size() > 18 || !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  return static_cast<std::size_t>(std::stoull(text));
}

// a * b, or nullopt when it does not fit: header counts come from the file, and a product that
// wraps would pass the size checks and read past the data.
inline std::optional<std::size_t> multiply(std::size_t a, std::size_t b) {
  std::size_t product = 0;
  if (__builtin_mul_overflow(a, b, &product)) return std::nullopt;
  return product;
}

inline std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

/// Files up to this size (scans) are read into a buffer of the reading thread's that the next
/// read reuses; larger ones (a prior map) into a buffer of their own.
constexpr std::uint64_t kReusedBufferLimit = std::uint64_t{8} << 20;

/// A file's bytes, read whole. A dataset's scans are read one after the other, and new memory for
/// each (growing as it is read) cost more than the parsing (a scan of 95k points: 6.7 ms a scan
/// before, two thirds of it page faults and copies): they share the thread's buffer, valid until
/// the thread's next read. A map-sized file gets its own, freed with this object, so that a
/// process does not keep a map's worth of buffer for the rest of its life.
class FileBytes {
 public:
  std::string_view view() const { return view_; }

 private:
  friend Result<FileBytes> read_all(const std::string& path);
  std::unique_ptr<ByteBuffer> owned_;
  std::string_view view_;
};

inline Result<FileBytes> read_all(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Status::error(Status::Code::kNotFound, path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) return Status::error(Status::Code::kIoError, path + ": is a folder, not a file");
  auto file = RecordingFile::open(path);
  if (!file) return Status::error(Status::Code::kIoError, path + ": cannot open for reading");
  thread_local ByteBuffer reused;
  FileBytes bytes;
  ByteBuffer* buffer = &reused;
  if (file->size() > kReusedBufferLimit) {
    bytes.owned_ = std::make_unique<ByteBuffer>();
    buffer = bytes.owned_.get();
  }
  if (Status s = file->read(0, static_cast<std::size_t>(file->size()), *buffer); !s) return s;
  bytes.view_ = std::string_view(reinterpret_cast<const char*>(buffer->data()), buffer->size());
  return bytes;
}

// Scalar types that appear in point cloud files.
enum class Scalar { kI8, kU8, kI16, kU16, kI32, kU32, kI64, kU64, kF32, kF64 };

inline std::size_t scalar_size(Scalar s) {
  switch (s) {
    case Scalar::kI8:
    case Scalar::kU8: return 1;
    case Scalar::kI16:
    case Scalar::kU16: return 2;
    case Scalar::kI32:
    case Scalar::kU32:
    case Scalar::kF32: return 4;
    case Scalar::kI64:
    case Scalar::kU64:
    case Scalar::kF64: return 8;
  }
  return 0;
}

inline bool is_integer(Scalar s) { return s != Scalar::kF32 && s != Scalar::kF64; }

template <typename T>
T load(const char* p, bool swap) {
  T value;
  if (!swap) {
    std::memcpy(&value, p, sizeof(T));
  } else {
    char bytes[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i) bytes[i] = p[sizeof(T) - 1 - i];
    std::memcpy(&value, bytes, sizeof(T));
  }
  return value;
}

inline double load_scalar(const char* p, Scalar s, bool swap) {
  switch (s) {
    case Scalar::kI8: return load<std::int8_t>(p, swap);
    case Scalar::kU8: return load<std::uint8_t>(p, swap);
    case Scalar::kI16: return load<std::int16_t>(p, swap);
    case Scalar::kU16: return load<std::uint16_t>(p, swap);
    case Scalar::kI32: return load<std::int32_t>(p, swap);
    case Scalar::kU32: return load<std::uint32_t>(p, swap);
    case Scalar::kI64: return static_cast<double>(load<std::int64_t>(p, swap));
    case Scalar::kU64: return static_cast<double>(load<std::uint64_t>(p, swap));
    case Scalar::kF32: return load<float>(p, swap);
    case Scalar::kF64: return load<double>(p, swap);
  }
  return 0.0;
}

// Which channel of PointCloud a file field feeds.
enum class Channel { kNone, kX, kY, kZ, kIntensity, kRing, kTime };

inline Channel channel_of(const std::string& name) {
  const std::string n = lower(name);
  if (n == "x") return Channel::kX;
  if (n == "y") return Channel::kY;
  if (n == "z") return Channel::kZ;
  if (n == "intensity" || n == "scalar_intensity" || n == "reflectivity" || n == "i") return Channel::kIntensity;
  if (n == "ring" || n == "line" || n == "laser_id") return Channel::kRing;
  if (n == "t" || n == "time" || n == "timestamp" || n == "time_offset") return Channel::kTime;
  return Channel::kNone;
}

struct Field {
  std::string name;
  Scalar type = Scalar::kF32;
  std::size_t count = 1;
  std::size_t offset = 0;  ///< within a binary record
  Channel channel = Channel::kNone;
};

// Builds the cloud from decoded values; `value(i, f)` returns field f of point i.
template <typename ValueFn>
Status assemble(const std::string& path, const std::vector<Field>& fields, std::size_t n, ValueFn value, PointCloud& cloud,
                CloudReadReport* report) {
  int fx = -1, fy = -1, fz = -1, fi = -1, fr = -1, ft = -1;
  for (std::size_t f = 0; f < fields.size(); ++f) {
    switch (fields[f].channel) {
      case Channel::kX: fx = static_cast<int>(f); break;
      case Channel::kY: fy = static_cast<int>(f); break;
      case Channel::kZ: fz = static_cast<int>(f); break;
      case Channel::kIntensity:
        if (fi < 0) fi = static_cast<int>(f);
        break;
      case Channel::kRing:
        if (fr < 0) fr = static_cast<int>(f);
        break;
      case Channel::kTime:
        if (ft < 0) ft = static_cast<int>(f);
        break;
      case Channel::kNone: break;
    }
  }
  if (fx < 0 || fy < 0 || fz < 0) {
    std::string names;
    for (const Field& f : fields) names += (names.empty() ? "" : " ") + f.name;
    return parse_error(path, "no x y z fields (fields: " + (names.empty() ? std::string("none") : names) + ")");
  }
  // Integer time fields are nanoseconds (Ouster and Hesai drivers); floating ones are seconds.
  const double time_scale = (ft >= 0 && is_integer(fields[ft].type)) ? 1e-9 : 1.0;

  cloud.clear();
  cloud.points.reserve(n);
  if (fi >= 0) cloud.intensities.reserve(n);
  if (fr >= 0) cloud.rings.reserve(n);
  if (ft >= 0) cloud.times.reserve(n);
  std::size_t dropped = 0;
  constexpr double kFloatMax = std::numeric_limits<float>::max();
  // A coordinate beyond float's range would become an infinite point: it is dropped like one.
  const auto in_float_range = [&](double v) { return std::abs(v) <= kFloatMax; };
  for (std::size_t i = 0; i < n; ++i) {
    const double x = value(i, fx), y = value(i, fy), z = value(i, fz);
    if (!in_float_range(x) || !in_float_range(y) || !in_float_range(z)) {  // NaN, Inf or beyond float: dropped
      ++dropped;
      continue;
    }
    cloud.points.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    if (fi >= 0) cloud.intensities.push_back(static_cast<float>(value(i, fi)));
    if (fr >= 0) {
      const double v = value(i, fr);
      if (!(v >= 0.0 && v <= 65535.0))
        return parse_error(path, "point " + std::to_string(i) + ": ring " + std::to_string(v) + " is not in 0..65535");
      cloud.rings.push_back(static_cast<std::uint16_t>(v));
    }
    if (ft >= 0) cloud.times.push_back(static_cast<float>(value(i, ft) * time_scale));
  }
  if (report) {
    report->dropped_non_finite = dropped;
    report->fields.clear();
    for (const Field& f : fields) report->fields.push_back(f.name);
  }
  return Status::ok();
}

/// A text header's lines, one by one, without their line ends ("\n" or "\r\n").
class HeaderLines {
 public:
  explicit HeaderLines(std::string_view bytes) : bytes_(bytes) {}
  /// The next line; false at the end of the bytes.
  bool next(std::string& line) {
    if (pos_ >= bytes_.size()) return false;
    const std::size_t end = bytes_.find('\n', pos_);
    line.assign(bytes_.substr(pos_, end == std::string_view::npos ? std::string_view::npos : end - pos_));
    pos_ = end == std::string_view::npos ? bytes_.size() : end + 1;
    ++number_;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  }
  int number() const { return number_; }            ///< 1-based, of the line next() gave last
  std::size_t offset() const { return pos_; }      ///< where the line after it starts

 private:
  std::string_view bytes_;
  std::size_t pos_ = 0;
  int number_ = 0;
};

Result<PointCloud> read_ply(const std::string& path, CloudReadReport* report);
Result<PointCloud> read_kitti_bin(const std::string& path, CloudReadReport* report);

}  // namespace tether::cloud_file
