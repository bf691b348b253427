// Point cloud files: PLY (ascii, binary little and big endian) and KITTI .bin.
#include "cloud_file_parts.hpp"

#include <fstream>
#include <new>
#include <sstream>

namespace tether::cloud_file {

namespace {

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

}  // namespace

Result<PointCloud> read_ply(const std::string& path, CloudReadReport* report) {
  auto data = read_all(path);
  if (!data) return data.status();
  const std::string_view bytes = data->view();
  if (bytes.empty()) return parse_error(path, "empty file");
  if (bytes.compare(0, 3, "ply") != 0) return parse_error(path, 1, "not a PLY file (no 'ply' magic)");

  std::string format;
  std::vector<Field> fields;
  std::size_t vertices = 0;
  bool in_vertex = false, seen_vertex = false, header_done = false;
  HeaderLines lines(bytes);
  std::string line;
  while (lines.next(line)) {
    const int line_no = lines.number();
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
  const char* body = bytes.data() + lines.offset();
  const std::size_t body_size = bytes.size() - lines.offset();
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
    int data_line = lines.number();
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
  const std::string_view bytes = data->view();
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

}  // namespace tether::cloud_file
