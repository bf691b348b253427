// Point cloud files: PCD (ascii, binary, binary_compressed), PLY (ascii, binary) and KITTI .bin.
#include <tether/io.hpp>
#include <tether/recording_file.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <optional>
#include <sstream>
#include <string_view>

namespace tether {

namespace {

Status parse_error(const std::string& path, const std::string& reason) {
  return Status::error(Status::Code::kParseError, path + ": " + reason);
}

Status parse_error(const std::string& path, int line, const std::string& reason) {
  return Status::error(Status::Code::kParseError, path + ":" + std::to_string(line) + ": " + reason);
}

// A count of a header (PCD WIDTH, HEIGHT, POINTS; PLY element sizes): digits only. std::stoul
// and stream extraction accept "-5" and wrap it to 2^64 - 5.
std::optional<std::size_t> parse_count(const std::string& text) {
  if (text.empty() || text.size() > 18 || !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  return static_cast<std::size_t>(std::stoull(text));
}

// a * b, or nullopt when it does not fit: header counts come from the file, and a product that
// wraps would pass the size checks and read past the data.
std::optional<std::size_t> multiply(std::size_t a, std::size_t b) {
  std::size_t product = 0;
  if (__builtin_mul_overflow(a, b, &product)) return std::nullopt;
  return product;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

/// The whole file, in a buffer of this thread's that the next call reuses: a dataset's scans are
/// read one after the other, and new memory for each (growing as it is read) cost more than the
/// parsing (a scan of 95k points: 6.7 ms a scan before, with two thirds in page faults and copies).
Result<std::string_view> read_all(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Status::error(Status::Code::kNotFound, path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) return Status::error(Status::Code::kIoError, path + ": is a folder, not a file");
  auto file = RecordingFile::open(path);
  if (!file) return Status::error(Status::Code::kIoError, path + ": cannot open for reading");
  thread_local ByteBuffer buffer;
  if (Status s = file->read(0, static_cast<std::size_t>(file->size()), buffer); !s) return s;
  return std::string_view(reinterpret_cast<const char*>(buffer.data()), buffer.size());
}

// Scalar types that appear in point cloud files.
enum class Scalar { kI8, kU8, kI16, kU16, kI32, kU32, kI64, kU64, kF32, kF64 };

std::size_t scalar_size(Scalar s) {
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

bool is_integer(Scalar s) { return s != Scalar::kF32 && s != Scalar::kF64; }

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

double load_scalar(const char* p, Scalar s, bool swap) {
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

Channel channel_of(const std::string& name) {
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

// ---------------------------------------------------------------------------------------- PCD

// LZF decompression as used by PCD's binary_compressed; returns false on corrupt input.
bool lzf_decompress(const unsigned char* in, std::size_t in_size, unsigned char* out, std::size_t out_size) {
  std::size_t ip = 0, op = 0;
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {  // a literal run of ctrl + 1 bytes
      const std::size_t len = ctrl + 1;
      if (ip + len > in_size || op + len > out_size) return false;
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {  // a back reference
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_size) return false;
        len += in[ip++];
      }
      if (ip >= in_size) return false;
      const std::size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (back > op || op + len > out_size) return false;
      for (std::size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];
    }
  }
  return op == out_size;
}

Result<PointCloud> read_pcd(const std::string& path, CloudReadReport* report) {
  auto data = read_all(path);
  if (!data) return data.status();
  const std::string_view bytes = *data;
  if (bytes.empty()) return parse_error(path, "empty file");

  std::vector<Field> fields;
  std::vector<std::string> sizes, types, counts;
  std::size_t width = 0, height = 1, points = 0;
  bool has_points = false;
  std::string encoding;
  std::size_t pos = 0;
  int line_no = 0;
  while (pos < bytes.size()) {
    const std::size_t end = bytes.find('\n', pos);
    std::string line(bytes.substr(pos, end == std::string::npos ? std::string::npos : end - pos));
    pos = end == std::string::npos ? bytes.size() : end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    std::string key;
    in >> key;
    std::vector<std::string> values;
    for (std::string v; in >> v;) values.push_back(v);
    try {
      if (key == "VERSION") {
      } else if (key == "FIELDS") {
        for (const auto& v : values) fields.push_back(Field{v, Scalar::kF32, 1, 0, channel_of(v)});
      } else if (key == "SIZE") {
        sizes = values;
      } else if (key == "TYPE") {
        types = values;
      } else if (key == "COUNT") {
        counts = values;
      } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
        const std::optional<std::size_t> n = values.size() == 1 ? parse_count(values[0]) : std::nullopt;
        if (!n) return parse_error(path, line_no, key + " must be one non-negative integer: '" + line + "'");
        (key == "WIDTH" ? width : key == "HEIGHT" ? height : points) = *n;
        has_points = has_points || key == "POINTS";
      } else if (key == "VIEWPOINT") {
      } else if (key == "DATA") {
        encoding = values.at(0);
        break;
      } else {
        return parse_error(path, line_no, "unknown PCD header line '" + key + "'");
      }
    } catch (const std::exception&) {
      return parse_error(path, line_no, "malformed PCD header line '" + line + "'");
    }
  }
  if (encoding.empty()) return parse_error(path, "not a PCD file, or its header is truncated (no DATA line)");
  if (fields.empty()) return parse_error(path, "PCD header has no FIELDS line");
  if (sizes.size() != fields.size() || types.size() != fields.size()) {
    return parse_error(path, "PCD header: FIELDS, SIZE and TYPE have different lengths");
  }
  if (!counts.empty() && counts.size() != fields.size()) return parse_error(path, "PCD header: COUNT has the wrong length");
  const std::optional<std::size_t> area = multiply(width, height);
  if (!area)
    return parse_error(
        path, "PCD header: WIDTH x HEIGHT (" + std::to_string(width) + " x " + std::to_string(height) + ") is too large");
  if (!has_points) points = *area;
  if (points != *area) {
    return parse_error(path, "PCD header: WIDTH x HEIGHT (" + std::to_string(width) + " x " + std::to_string(height) + " = " +
                                 std::to_string(*area) + ") disagrees with POINTS " + std::to_string(points));
  }

  std::size_t record = 0;
  for (std::size_t f = 0; f < fields.size(); ++f) {
    const std::size_t size = std::strtoul(sizes[f].c_str(), nullptr, 10);
    const char type = types[f].empty() ? '?' : types[f][0];
    Scalar s;
    if (type == 'F' && size == 4)
      s = Scalar::kF32;
    else if (type == 'F' && size == 8)
      s = Scalar::kF64;
    else if (type == 'U' && size == 1)
      s = Scalar::kU8;
    else if (type == 'U' && size == 2)
      s = Scalar::kU16;
    else if (type == 'U' && size == 4)
      s = Scalar::kU32;
    else if (type == 'U' && size == 8)
      s = Scalar::kU64;
    else if (type == 'I' && size == 1)
      s = Scalar::kI8;
    else if (type == 'I' && size == 2)
      s = Scalar::kI16;
    else if (type == 'I' && size == 4)
      s = Scalar::kI32;
    else if (type == 'I' && size == 8)
      s = Scalar::kI64;
    else
      return parse_error(path, "field '" + fields[f].name + "' has unsupported TYPE/SIZE " + types[f] + "/" + sizes[f]);
    fields[f].type = s;
    // A field's COUNT: a small positive integer (a descriptor of a few hundred values at most).
    const std::optional<std::size_t> count = counts.empty() ? std::optional<std::size_t>(1) : parse_count(counts[f]);
    if (!count || *count == 0 || *count > 65536)
      return parse_error(path, "field '" + fields[f].name + "' has COUNT '" + (counts.empty() ? "" : counts[f]) + "' (1..65536)");
    fields[f].count = *count;
    fields[f].offset = record;
    record += scalar_size(s) * fields[f].count;  // at most 8 * 65536 a field: no overflow for any header a file holds
  }
  const std::optional<std::size_t> data_size = multiply(record, points);
  if (!data_size)
    return parse_error(
        path, "PCD header: " + std::to_string(points) + " points of " + std::to_string(record) + " bytes do not fit in memory");

  PointCloud cloud;
  const char* body = bytes.data() + pos;
  const std::size_t body_size = bytes.size() - pos;
  Status status;
  if (encoding == "binary") {
    const std::size_t needed = *data_size;
    if (body_size < needed) {
      return parse_error(path, "truncated: " + std::to_string(points) + " points need " + std::to_string(needed) +
                                   " bytes of data, the file has " + std::to_string(body_size));
    }
    status = assemble(
        path, fields, points,
        [&](std::size_t i, int f) { return load_scalar(body + i * record + fields[f].offset, fields[f].type, false); }, cloud,
        report);
  } else if (encoding == "binary_compressed") {
    if (body_size < 8) return parse_error(path, "truncated: no compressed block header");
    const std::uint32_t compressed = load<std::uint32_t>(body, false);
    const std::uint32_t uncompressed = load<std::uint32_t>(body + 4, false);
    if (body_size - 8 < compressed) return parse_error(path, "truncated: the compressed block is shorter than its header says");
    if (uncompressed != *data_size) return parse_error(path, "binary_compressed: the block size does not match POINTS");
    // LZF gives at most 264 bytes for a 3-byte back reference: a block that claims more than 88
    // times its compressed size is corrupt, and is refused before the memory for it is taken.
    if (static_cast<std::uint64_t>(uncompressed) > 88ull * compressed)
      return parse_error(path, "binary_compressed: " + std::to_string(compressed) + " compressed bytes cannot hold " +
                                   std::to_string(uncompressed) + " (corrupt header)");
    std::vector<unsigned char> raw(uncompressed);
    if (points > 0 && !lzf_decompress(reinterpret_cast<const unsigned char*>(body + 8), compressed, raw.data(), raw.size())) {
      return parse_error(path, "binary_compressed: corrupt LZF data");
    }
    // Column-major: each field's values for all points, one field after the other.
    std::vector<std::size_t> column(fields.size());
    std::size_t offset = 0;
    for (std::size_t f = 0; f < fields.size(); ++f) {
      column[f] = offset;
      offset += scalar_size(fields[f].type) * fields[f].count * points;
    }
    const char* base = reinterpret_cast<const char*>(raw.data());
    status = assemble(
        path, fields, points,
        [&](std::size_t i, int f) {
          return load_scalar(base + column[f] + i * scalar_size(fields[f].type) * fields[f].count, fields[f].type, false);
        },
        cloud, report);
  } else if (encoding == "ascii") {
    std::size_t total_values = 0;
    std::vector<std::size_t> first(fields.size());
    for (std::size_t f = 0; f < fields.size(); ++f) {
      first[f] = total_values;
      total_values += fields[f].count;
    }
    // Every value takes at least one byte: more values than bytes is a truncated file, said before
    // the memory for them is taken.
    const std::optional<std::size_t> num_values = multiply(points, total_values);
    if (!num_values || *num_values > body_size) {
      return parse_error(path, "truncated: " + std::to_string(points) + " points of " + std::to_string(total_values) +
                                   " values cannot fit in the " + std::to_string(body_size) + " bytes of data");
    }
    std::vector<double> values;
    values.reserve(*num_values);
    const char* p = body;
    const char* end = body + body_size;
    int data_line = line_no + 1;
    for (std::size_t i = 0; i < points; ++i) {
      for (std::size_t k = 0; k < total_values; ++k) {
        while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) {
          if (*p == '\n') ++data_line;
          ++p;
        }
        if (p >= end) {
          return parse_error(path, "truncated: expected " + std::to_string(points) + " points, found " + std::to_string(i));
        }
        char* next = nullptr;
        const double v = std::strtod(p, &next);
        if (next == p) {
          const char* q = p;
          while (q < end && q - p < 32 && *q != ' ' && *q != '\t' && *q != '\r' && *q != '\n') ++q;
          return parse_error(path, data_line, "not a number: '" + std::string(p, q) + "'");
        }
        values.push_back(v);
        p = next;
      }
    }
    status = assemble(
        path, fields, points, [&](std::size_t i, int f) { return values[i * total_values + first[f]]; }, cloud, report);
  } else {
    return parse_error(path, "unsupported PCD DATA encoding '" + encoding + "' (ascii, binary, binary_compressed)");
  }
  if (!status) return status;
  return cloud;
}

// ---------------------------------------------------------------------------------------- PLY

bool parse_ply_type(const std::string& word, Scalar& s) {
  static const std::pair<const char*, Scalar> kTypes[] = {
      {"char", Scalar::kI8},   {"int8", Scalar::kI8},     {"uchar", Scalar::kU8},   {"uint8", Scalar::kU8},
      {"short", Scalar::kI16}, {"int16", Scalar::kI16},   {"ushort", Scalar::kU16}, {"uint16", Scalar::kU16},
      {"int", Scalar::kI32},   {"int32", Scalar::kI32},   {"uint", Scalar::kU32},   {"uint32", Scalar::kU32},
      {"float", Scalar::kF32}, {"float32", Scalar::kF32}, {"double", Scalar::kF64}, {"float64", Scalar::kF64}};
  for (const auto& [name, type] : kTypes) {
    if (word == name) {
      s = type;
      return true;
    }
  }
  return false;
}

Result<PointCloud> read_ply(const std::string& path, CloudReadReport* report) {
  auto data = read_all(path);
  if (!data) return data.status();
  const std::string_view bytes = *data;
  if (bytes.empty()) return parse_error(path, "empty file");
  if (bytes.compare(0, 3, "ply") != 0) return parse_error(path, 1, "not a PLY file (no 'ply' magic)");

  std::string format;
  std::vector<Field> fields;
  std::size_t vertices = 0;
  bool in_vertex = false, seen_vertex = false, header_done = false;
  std::size_t pos = 0;
  int line_no = 0;
  while (pos < bytes.size()) {
    const std::size_t end = bytes.find('\n', pos);
    std::string line(bytes.substr(pos, end == std::string::npos ? std::string::npos : end - pos));
    pos = end == std::string::npos ? bytes.size() : end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "end_header") {
      header_done = true;
      break;
    }
    if (key == "format") {
      in >> format;
    } else if (key == "element") {
      std::string name, count_text, rest;
      in >> name >> count_text;
      const std::optional<std::size_t> parsed = parse_count(count_text);
      if (name.empty() || !parsed || (in >> rest))
        return parse_error(path, line_no, "element '" + name + "': the count must be one non-negative integer: '" + line + "'");
      const std::size_t count = *parsed;
      if (name == "vertex") {
        if (seen_vertex) return parse_error(path, line_no, "two vertex elements");
        in_vertex = seen_vertex = true;
        vertices = count;
      } else {
        if (!seen_vertex && count > 0)
          return parse_error(path, line_no, "element '" + name + "' before the vertices is not supported");
        in_vertex = false;
      }
    } else if (key == "property" && in_vertex) {
      std::string type, name;
      in >> type;
      if (type == "list") return parse_error(path, line_no, "list properties in vertices are not supported");
      in >> name;
      Scalar s;
      if (!parse_ply_type(type, s)) return parse_error(path, line_no, "unknown property type '" + type + "'");
      fields.push_back(Field{name, s, 1, 0, channel_of(name)});
    }
  }
  if (!header_done) return parse_error(path, "truncated PLY header (no end_header)");
  if (!seen_vertex) return parse_error(path, "no vertex element");
  std::size_t record = 0;
  for (Field& f : fields) {
    f.offset = record;
    record += scalar_size(f.type);
  }

  PointCloud cloud;
  const char* body = bytes.data() + pos;
  const std::size_t body_size = bytes.size() - pos;
  Status status;
  if (format == "binary_little_endian" || format == "binary_big_endian") {
    const bool swap = format == "binary_big_endian";
    const std::optional<std::size_t> needed = multiply(record, vertices);
    if (!needed) {
      return parse_error(path, "truncated: " + std::to_string(vertices) + " vertices of " + std::to_string(record) +
                                   " bytes do not fit in the " + std::to_string(body_size) + " bytes of data");
    }
    if (body_size < *needed) {
      return parse_error(path, "truncated: " + std::to_string(vertices) + " vertices need " + std::to_string(*needed) +
                                   " bytes, the file has " + std::to_string(body_size));
    }
    status = assemble(
        path, fields, vertices,
        [&](std::size_t i, int f) { return load_scalar(body + i * record + fields[f].offset, fields[f].type, swap); }, cloud,
        report);
  } else if (format == "ascii") {
    const std::optional<std::size_t> num_values = multiply(vertices, fields.size());
    if (!num_values || *num_values > body_size) {
      return parse_error(path, "truncated: " + std::to_string(vertices) + " vertices of " + std::to_string(fields.size()) +
                                   " values cannot fit in the " + std::to_string(body_size) + " bytes of data");
    }
    std::vector<double> values;
    values.reserve(*num_values);
    std::istringstream in(std::string(body, body_size));
    int data_line = line_no;
    std::string line;
    for (std::size_t i = 0; i < vertices; ++i) {
      if (!std::getline(in, line)) {
        return parse_error(path, "truncated: expected " + std::to_string(vertices) + " vertices, found " + std::to_string(i));
      }
      ++data_line;
      std::istringstream row(line);
      for (std::size_t f = 0; f < fields.size(); ++f) {
        double v;
        if (!(row >> v)) return parse_error(path, data_line, "expected " + std::to_string(fields.size()) + " numbers");
        values.push_back(v);
      }
    }
    status = assemble(
        path, fields, vertices, [&](std::size_t i, int f) { return values[i * fields.size() + f]; }, cloud, report);
  } else {
    return parse_error(path, "unsupported PLY format '" + format + "'");
  }
  if (!status) return status;
  return cloud;
}

// ---------------------------------------------------------------------------------- KITTI .bin

Result<PointCloud> read_kitti_bin(const std::string& path, CloudReadReport* report) {
  auto data = read_all(path);
  if (!data) return data.status();
  const std::string_view bytes = *data;
  if (bytes.empty()) return parse_error(path, "empty file");
  if (bytes.size() % 16 != 0) {
    return parse_error(path, "size " + std::to_string(bytes.size()) + " is not a multiple of 16 bytes (float32 x y z intensity)");
  }
  const std::vector<Field> fields = {{"x", Scalar::kF32, 1, 0, Channel::kX},
                                     {"y", Scalar::kF32, 1, 4, Channel::kY},
                                     {"z", Scalar::kF32, 1, 8, Channel::kZ},
                                     {"intensity", Scalar::kF32, 1, 12, Channel::kIntensity}};
  PointCloud cloud;
  Status status = assemble(
      path, fields, bytes.size() / 16,
      [&](std::size_t i, int f) { return static_cast<double>(load<float>(bytes.data() + i * 16 + fields[f].offset, false)); },
      cloud, report);
  if (!status) return status;
  return cloud;
}

}  // namespace

Result<PointCloud> read_point_cloud(const std::string& path, CloudReadReport* report) {
  const std::string ext = lower(std::filesystem::path(path).extension().string());
  // A map larger than the memory the process may take is an error like any other, not a crash.
  try {
    if (ext == ".pcd") return read_pcd(path, report);
    if (ext == ".ply") return read_ply(path, report);
    if (ext == ".bin") return read_kitti_bin(path, report);
  } catch (const std::bad_alloc&) {
    std::error_code ec;
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    return Status::error(Status::Code::kIoError, path + ": not enough memory to read it" +
                                                     (ec ? std::string() : " (" + std::to_string(size) + " bytes)"));
  }
  return Status::error(Status::Code::kUnsupported, path + ": unknown point cloud format '" + ext + "' (.pcd, .ply, .bin)");
}

Status write_pcd(const std::string& path, const PointCloud& cloud) {
  if (!cloud.consistent()) return Status::error(Status::Code::kInvalidArgument, path + ": inconsistent point cloud channels");
  const std::size_t n = cloud.size();
  std::string fields = "x y z", sizes = "4 4 4", types = "F F F", counts = "1 1 1";
  std::size_t record = 12;
  if (cloud.has_intensities()) {
    fields += " intensity";
    sizes += " 4";
    types += " F";
    counts += " 1";
    record += 4;
  }
  if (cloud.has_times()) {
    fields += " t";
    sizes += " 4";
    types += " F";
    counts += " 1";
    record += 4;
  }
  if (cloud.has_rings()) {
    fields += " ring";
    sizes += " 2";
    types += " U";
    counts += " 1";
    record += 2;
  }

  std::string body(record * n, '\0');
  for (std::size_t i = 0; i < n; ++i) {
    char* p = body.data() + i * record;
    std::memcpy(p, cloud.points[i].data(), 12);
    p += 12;
    if (cloud.has_intensities()) {
      std::memcpy(p, &cloud.intensities[i], 4);
      p += 4;
    }
    if (cloud.has_times()) {
      std::memcpy(p, &cloud.times[i], 4);
      p += 4;
    }
    if (cloud.has_rings()) {
      std::memcpy(p, &cloud.rings[i], 2);
    }
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Status::error(Status::Code::kIoError, path + ": cannot open for writing");
  out << "# .PCD v0.7 - written by tether\nVERSION 0.7\nFIELDS " << fields << "\nSIZE " << sizes << "\nTYPE " << types
      << "\nCOUNT " << counts << "\nWIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  out.write(body.data(), static_cast<std::streamsize>(body.size()));
  out.close();
  if (!out) return Status::error(Status::Code::kIoError, path + ": write failed");
  return Status::ok();
}

}  // namespace tether
