// Point cloud files: PCD (ascii, binary, binary_compressed), and read_point_cloud() for every format
// (PLY and KITTI .bin: io_ply.cpp).
#include <tether/io.hpp>
#include <tether/recording_file.hpp>

#include "cloud_file_parts.hpp"

#include <algorithm>
#include <cerrno>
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

namespace cloud_file {
namespace {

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
  const std::string_view bytes = data->view();
  if (bytes.empty()) return parse_error(path, "empty file");

  std::vector<Field> fields;
  std::vector<std::string> sizes, types, counts;
  std::size_t width = 0, height = 1, points = 0;
  bool has_points = false;
  std::string encoding;
  HeaderLines lines(bytes);
  std::string line;
  while (lines.next(line)) {
    const int line_no = lines.number();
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
  const char* body = bytes.data() + lines.offset();
  const std::size_t body_size = bytes.size() - lines.offset();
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
    int data_line = lines.number() + 1;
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


}  // namespace
}  // namespace cloud_file


Result<PointCloud> read_point_cloud(const std::string& path, CloudReadReport* report) {
  const std::string ext = cloud_file::lower(std::filesystem::path(path).extension().string());
  // A map larger than the memory the process may take is an error like any other, not a crash.
  try {
    if (ext == ".pcd") return cloud_file::read_pcd(path, report);
    if (ext == ".ply") return cloud_file::read_ply(path, report);
    if (ext == ".bin") return cloud_file::read_kitti_bin(path, report);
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
  errno = 0;
  out << "# .PCD v0.7 - written by tether\nVERSION 0.7\nFIELDS " << fields << "\nSIZE " << sizes << "\nTYPE " << types
      << "\nCOUNT " << counts << "\nWIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  out.write(body.data(), static_cast<std::streamsize>(body.size()));
  out.close();
  if (!out) {
    // A full disk (ENOSPC) or the file-size limit (EFBIG) shows in errno.
    return Status::error(Status::Code::kIoError,
                         path + ": write failed" + (errno != 0 ? std::string(": ") + std::strerror(errno) : std::string()));
  }
  return Status::ok();
}

}  // namespace tether
