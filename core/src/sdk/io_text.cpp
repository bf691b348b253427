// Text formats: IMU CSV, TUM and KITTI trajectories.
#include <tether/io.hpp>

#include "text_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace tether {

namespace {

using detail::DataLines;

// Splits a line on commas and whitespace into numbers. Returns false if a token is not a number.
bool parse_numbers(const std::string& line, std::vector<double>& out, std::string& bad_token) {
  out.clear();
  const char* p = line.c_str();
  while (*p) {
    while (*p == ' ' || *p == '\t' || *p == ',' || *p == '\r') ++p;
    if (!*p) break;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(p, &end);
    if (end == p || (*end && *end != ' ' && *end != '\t' && *end != ',' && *end != '\r')) {
      const char* q = p;
      while (*q && *q != ' ' && *q != '\t' && *q != ',') ++q;
      bad_token.assign(p, q);
      return false;
    }
    out.push_back(v);
    p = end;
  }
  return true;
}

// strtod takes "inf", "nan" and gives +-inf for a value beyond double's range ("1e3080").
bool all_finite(const std::vector<double>& values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

bool starts_with_letter(const std::string& line) {
  for (char c : line) {
    if (c == ' ' || c == '\t') continue;
    return std::isalpha(static_cast<unsigned char>(c)) != 0;
  }
  return false;
}

// The shortest of %.15g / %.17g that reads back as the same double.
std::string format_double(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.15g", v);
  if (std::strtod(buffer, nullptr) != v) std::snprintf(buffer, sizeof(buffer), "%.17g", v);
  return buffer;
}

}  // namespace

Result<std::vector<ImuSample>> read_imu_csv(const std::string& path, const ImuCsvFormat& format) {
  if (format.columns.size() != 7) {
    return Status::error(Status::Code::kInvalidArgument, path + ": the IMU column map needs 7 indices (stamp ax ay az gx gy gz)");
  }
  int max_column = 0;
  for (int c : format.columns) {
    if (c < 0) return Status::error(Status::Code::kInvalidArgument, path + ": negative IMU column index");
    max_column = std::max(max_column, c);
  }
  DataLines lines;
  if (Status s = lines.open(path); !s) return s;

  std::vector<ImuSample> samples;
  std::vector<double> values;
  std::string bad;
  int previous_line = 0;
  bool first_data = true;
  while (lines.next()) {
    const std::string& line = lines.line();
    // One header line of column names is allowed before the data.
    if (first_data && samples.empty() && starts_with_letter(line)) continue;
    first_data = false;
    if (!parse_numbers(line, values, bad)) return lines.error("not a number: '" + bad + "'");
    if (static_cast<int>(values.size()) <= max_column) {
      return lines.error("expected at least " + std::to_string(max_column + 1) + " columns, got " +
                         std::to_string(values.size()));
    }
    ImuSample s;
    s.stamp = values[format.columns[0]] * format.stamp_scale;
    s.acc = Vector3(values[format.columns[1]], values[format.columns[2]], values[format.columns[3]]) * format.acc_scale;
    s.gyro = Vector3(values[format.columns[4]], values[format.columns[5]], values[format.columns[6]]) * format.gyro_scale;
    if (!std::isfinite(s.stamp) || !s.acc.allFinite() || !s.gyro.allFinite()) return lines.error("non-finite value");
    if (!samples.empty() && s.stamp <= samples.back().stamp) {
      return lines.error("stamp " + format_double(s.stamp) + " does not increase (line " + std::to_string(previous_line) +
                         " has " + format_double(samples.back().stamp) + ")");
    }
    samples.push_back(s);
    previous_line = lines.number();
  }
  if (Status s = lines.finish(); !s) return s;
  if (samples.empty())
    return Status::error(Status::Code::kParseError, path + ": no IMU samples (only comments, a header or blank lines)");
  return samples;
}

Result<std::vector<ReferencePose>> read_tum(const std::string& path) {
  DataLines lines;
  if (Status s = lines.open(path); !s) return s;
  std::vector<ReferencePose> poses;
  std::vector<double> v;
  std::string bad;
  int previous_line = 0;
  while (lines.next()) {
    if (!parse_numbers(lines.line(), v, bad)) return lines.error("not a number: '" + bad + "'");
    if (v.size() != 8) return lines.error("expected 8 numbers (stamp x y z qx qy qz qw), got " + std::to_string(v.size()));
    if (!all_finite(v)) return lines.error("non-finite value");
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!std::isfinite(q.norm()) || std::abs(q.norm() - 1.0) > 1e-3) {
      return lines.error("the quaternion is not unit length (norm " + format_double(q.norm()) + ")");
    }
    if (!poses.empty() && !(v[0] > poses.back().stamp)) {
      return lines.error("stamp " + format_double(v[0]) + " does not increase (line " + std::to_string(previous_line) + " has " +
                         format_double(poses.back().stamp) + ")");
    }
    ReferencePose pose;
    pose.stamp = v[0];
    pose.T_world_imu.linear() = q.normalized().toRotationMatrix();
    pose.T_world_imu.translation() = Vector3(v[1], v[2], v[3]);
    poses.push_back(pose);
    previous_line = lines.number();
  }
  if (Status s = lines.finish(); !s) return s;
  if (poses.empty()) return Status::error(Status::Code::kParseError, path + ": no poses (only comments or blank lines)");
  return poses;
}

Result<std::vector<ReferencePose>> read_kitti(const std::string& path, const std::vector<double>* stamps) {
  DataLines lines;
  if (Status s = lines.open(path); !s) return s;
  std::vector<ReferencePose> poses;
  std::vector<double> v;
  std::string bad;
  while (lines.next()) {
    if (!parse_numbers(lines.line(), v, bad)) return lines.error("not a number: '" + bad + "'");
    if (v.size() != 12) return lines.error("expected 12 numbers (3x4 pose), got " + std::to_string(v.size()));
    if (!all_finite(v)) return lines.error("non-finite value");
    ReferencePose pose;
    Eigen::Matrix3d R;
    R << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
    pose.T_world_imu.linear() = R;
    pose.T_world_imu.translation() = Vector3(v[3], v[7], v[11]);
    pose.stamp = static_cast<double>(poses.size());
    poses.push_back(pose);
  }
  if (Status s = lines.finish(); !s) return s;
  if (stamps) {
    if (stamps->size() != poses.size()) {
      return Status::error(Status::Code::kInvalidArgument, path + ": " + std::to_string(poses.size()) + " poses but " +
                                                               std::to_string(stamps->size()) + " stamps");
    }
    for (std::size_t i = 0; i < poses.size(); ++i) poses[i].stamp = (*stamps)[i];
  }
  return poses;
}

std::string format_tum(double stamp, const Isometry3& T) {
  const Eigen::Quaterniond q(T.rotation());
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), "%.9f %.9g %.9g %.9g %.9g %.9g %.9g %.9g", stamp, T.translation().x(),
                T.translation().y(), T.translation().z(), q.x(), q.y(), q.z(), q.w());
  return buffer;
}

std::string format_kitti(const Isometry3& T) {
  const Eigen::Matrix<double, 3, 4> m = T.matrix().topRows<3>();
  char buffer[320];
  std::snprintf(buffer, sizeof(buffer), "%.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g", m(0, 0), m(0, 1), m(0, 2),
                m(0, 3), m(1, 0), m(1, 1), m(1, 2), m(1, 3), m(2, 0), m(2, 1), m(2, 2), m(2, 3));
  return buffer;
}

}  // namespace tether
