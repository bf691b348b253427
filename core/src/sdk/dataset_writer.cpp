#include <tether/dataset_writer.hpp>

#include <tether/io.hpp>

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace tether {

namespace fs = std::filesystem;

namespace {

Status io_error(const std::string& path, const std::string& what) {
  return Status::error(Status::Code::kIoError,
                       path + ": " + what + (errno != 0 ? std::string(" (") + std::strerror(errno) + ")" : ""));
}

Eigen::Quaterniond quaternion_of(const Isometry3& T) { return tum_quaternion(Eigen::Matrix3d(T.linear())); }

// %.17g with '.' as the decimal separator whatever the locale: 17 significant digits round-trip a double.
std::string g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

std::string tum_line(double stamp, const Isometry3& T) {
  const Eigen::Quaterniond q = quaternion_of(T);
  const Vector3 t = T.translation();
  return g17(stamp) + " " + g17(t.x()) + " " + g17(t.y()) + " " + g17(t.z()) + " " + g17(q.x()) + " " + g17(q.y()) + " " +
         g17(q.z()) + " " + g17(q.w());
}

Status write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return io_error(path, "cannot open for writing");
  out << text;
  out.close();
  if (!out) return io_error(path, "write failed");
  return Status::ok();
}

}  // namespace

Eigen::Quaterniond tum_quaternion(const Eigen::Matrix3d& R) {
  Eigen::Vector4d c = Eigen::Quaterniond(R).coeffs();  // x y z w
  // The largest component is recomputed from the others: well-conditioned, since it is >= 0.5.
  int big = 0;
  for (int i = 1; i < 4; ++i)
    if (std::abs(c[i]) > std::abs(c[big])) big = i;
  if (c[big] < 0.0) c = -c;
  const double grid = std::ldexp(1.0, -44);
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    if (i == big) continue;
    c[i] = std::round(c[i] / grid) * grid;
    sum += c[i] * c[i];
  }
  c[big] = std::sqrt(std::max(0.0, 1.0 - sum));
  return Eigen::Quaterniond(c[3], c[0], c[1], c[2]);
}

Eigen::Matrix3d tum_rotation(const Eigen::Quaterniond& q) {
  return Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
}

Isometry3 tum_canonical(const Isometry3& T) {
  Isometry3 out = T;
  out.linear() = tum_rotation(tum_quaternion(Eigen::Matrix3d(T.linear())));
  return out;
}

Status write_intervals_csv(const std::string& path, const std::vector<DatasetInterval>& intervals) {
  std::ostringstream out;
  out << "# start_s,end_s,label\n";
  for (const DatasetInterval& i : intervals) {
    if (i.label.find_first_of(",\n\r") != std::string::npos) {
      return Status::error(Status::Code::kInvalidArgument,
                           path + ": interval label '" + i.label + "' contains a comma or newline");
    }
    out << g17(i.start) << ',' << g17(i.end) << ',' << i.label << '\n';
  }
  return write_text(path, out.str());
}

DatasetWriter::~DatasetWriter() { close(); }

Status DatasetWriter::open(const std::string& dir, const DatasetMetadata& metadata) {
  close();
  errno = 0;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Status::error(Status::Code::kIoError, dir + ": cannot create the folder (" + ec.message() + ")");
  const fs::path scans = fs::path(dir) / "scans";
  fs::remove_all(scans, ec);
  fs::create_directories(scans, ec);
  if (ec) return Status::error(Status::Code::kIoError, scans.string() + ": cannot create the folder (" + ec.message() + ")");
  dir_ = dir;
  num_scans_ = num_points_ = num_imu_ = num_poses_ = num_skipped_ = 0;
  last_stamp_ = -1e300;

  const Eigen::Quaterniond q = quaternion_of(metadata.T_imu_lidar);
  const Vector3 t = metadata.T_imu_lidar.translation();
  std::string description = metadata.description;
  for (char& c : description)
    if (c == '"' || c == '\n' || c == '\\') c = ' ';
  std::ostringstream yaml;
  yaml << "description: \"" << description << "\"\n"
       << "T_imu_lidar: [" << g17(t.x()) << ", " << g17(t.y()) << ", " << g17(t.z()) << ", " << g17(q.x()) << ", " << g17(q.y())
       << ", " << g17(q.z()) << ", " << g17(q.w()) << "]\n";
  Status status = write_text((fs::path(dir) / "dataset.yaml").string(), yaml.str());
  if (!status) return status;

  auto open_file = [&](const fs::path& path, LineFile& file, const char* header) -> Status {
    auto opened = LineFile::create(path.string(), "");
    if (!opened) return opened.status();
    file = std::move(*opened);
    return header != nullptr ? file.write_line(header) : Status::ok();
  };
  if (!(status = open_file(fs::path(dir) / "imu.csv", imu_, "# stamp,ax,ay,az,gx,gy,gz"))) return status;
  if (!(status = open_file(fs::path(dir) / "groundtruth.tum", gt_, nullptr))) return status;
  if (!(status = open_file(scans / "stamps.txt", stamps_, nullptr))) return status;
  open_ = true;
  return Status::ok();
}

Status DatasetWriter::write(const Event& event) {
  if (!open_) return Status::error(Status::Code::kInvalidArgument, "dataset writer: write() before open()");
  const double stamp = stamp_of(event);
  if (!(stamp >= last_stamp_)) {
    return Status::error(Status::Code::kInvalidArgument,
                         dir_ + ": events out of order (stamp " + g17(stamp) + " after " + g17(last_stamp_) + ")");
  }
  last_stamp_ = stamp;
  if (const auto* imu = std::get_if<ImuSample>(&event)) {
    const std::string line = g17(imu->stamp) + "," + g17(imu->acc.x()) + "," + g17(imu->acc.y()) + "," + g17(imu->acc.z()) + "," +
                             g17(imu->gyro.x()) + "," + g17(imu->gyro.y()) + "," + g17(imu->gyro.z());
    if (Status status = imu_.write_line(line); !status) return status;
    ++num_imu_;
  } else if (const auto* scan = std::get_if<Scan>(&event)) {
    if (!scan->cloud) return Status::error(Status::Code::kInvalidArgument, dir_ + ": a scan without a cloud");
    if (num_scans_ >= 1000000) return Status::error(Status::Code::kUnsupported, dir_ + ": more than 999999 scans");
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu.pcd", num_scans_);
    const std::string path = (fs::path(dir_) / "scans" / name).string();
    // A scan counts once its PCD is whole and its stamp listed; a part of one is removed, so that
    // the folder still reads back (stamps.txt and scans/ must agree) when the disk is full.
    Status status = write_pcd(path, *scan->cloud);
    if (status) status = stamps_.write_line(g17(scan->cloud->stamp));
    if (!status) {
      std::error_code ec;
      fs::remove(path, ec);
      return status;
    }
    ++num_scans_;
    num_points_ += scan->cloud->size();
  } else if (const auto* pose = std::get_if<ReferencePose>(&event)) {
    if (Status status = gt_.write_line(tum_line(pose->stamp, pose->T_world_imu)); !status) return status;
    ++num_poses_;
  } else {
    ++num_skipped_;
  }
  return Status::ok();
}

Status DatasetWriter::write_map(const PointCloud& map) {
  PointCloud xyz;
  xyz.stamp = map.stamp;
  xyz.points = map.points;
  return write_pcd((fs::path(dir_) / "map.pcd").string(), xyz);
}

Status DatasetWriter::write_scenario(const std::string& yaml_text) {
  return write_text((fs::path(dir_) / "scenario.yaml").string(), yaml_text);
}

Status DatasetWriter::write_intervals(const std::vector<DatasetInterval>& intervals) {
  return write_intervals_csv((fs::path(dir_) / "intervals.csv").string(), intervals);
}

Status DatasetWriter::close() {
  open_ = false;
  Status imu = imu_.close(), gt = gt_.close(), stamps = stamps_.close();
  return !imu ? imu : !gt ? gt : stamps;
}

}  // namespace tether
