// source/dataset: replays a dataset folder (scans, imu.csv, groundtruth.tum, map.pcd).
// The folder format is documented in the README ("Dataset folders").
#include <tether/io.hpp>
#include <tether/log.hpp>
#include <tether/pose_config.hpp>
#include <tether/settings_table.hpp>
#include <tether/source.hpp>

#include <fnmatch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace tether {
namespace {

/// Parameters of source/dataset (see settings_table() for the docs).
struct DatasetSettings {
  std::string path;             ///< dataset folder
  std::string scans = "scans";  ///< subfolder, or a glob like "frame_*.pcd"
  std::string stamps;           ///< stamps file; "" = <scans folder>/stamps.txt if present
  double first_stamp = 0.0;     ///< [s] stamp of the first scan when there is no stamps file
  double scan_period = 0.1;     ///< [s] between scans when there is no stamps file
  std::string imu = "imu.csv";
  std::vector<int> imu_columns = {0, 1, 2, 3, 4, 5, 6};
  std::string imu_stamp_unit = "s";
  std::string acc_unit = "m/s2";
  std::string gyro_unit = "rad/s";
  std::string groundtruth = "groundtruth.tum";
  std::string point_time = "auto";  ///< relative | absolute | auto
};

// Order of simultaneous events: IMU first, then the scan, then its reference pose.
enum EventRank { kImuRank = 0, kScanRank = 1, kReferenceRank = 2 };

bool glob_match(const std::string& pattern, const std::string& name) { return ::fnmatch(pattern.c_str(), name.c_str(), 0) == 0; }

bool is_cloud_file(const fs::path& p) {
  const std::string ext = p.extension().string();
  return ext == ".pcd" || ext == ".ply" || ext == ".bin";
}

// A file name that is a number of seconds ("1647090478.400633.pcd").
bool stamp_from_name(const fs::path& p, double& stamp) {
  const std::string stem = p.stem().string();
  char* end = nullptr;
  stamp = std::strtod(stem.c_str(), &end);
  return end != stem.c_str() && *end == '\0' && stem.find('.') != std::string::npos;
}

class DatasetSource : public Source {
 public:
  static const SettingsTable<DatasetSettings>& settings_table() {
    using S = DatasetSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add_input_path("path", "the dataset folder", &S::path).required();
      t.add("scans", "", "scan files: a subfolder of `path`, or a glob in it such as \"frame_*.pcd\" (.pcd, .ply, .bin)",
            &S::scans);
      t.add("stamps", "", "file with one scan stamp [s] per line; default <scans>/stamps.txt, else numeric file names",
            &S::stamps);
      t.add("first_stamp", "s", "stamp of the first scan when the stamps come from scan_period", &S::first_stamp);
      t.add("scan_period", "s", "time between scans when there are no stamps", &S::scan_period).range(1e-4, 100.0);
      t.add("imu", "", "IMU file in `path` (\"\" for none)", &S::imu);
      t.add("imu_columns", "", "columns of stamp ax ay az gx gy gz in the IMU file", &S::imu_columns).size(7).at_least(0);
      t.add_enum("imu_stamp_unit", {"s", "ms", "us", "ns"}, "unit of the IMU stamps", &S::imu_stamp_unit);
      t.add_enum("acc_unit", {"m/s2", "g"}, "unit of the accelerometer columns", &S::acc_unit);
      t.add_enum("gyro_unit", {"rad/s", "deg/s"}, "unit of the gyro columns", &S::gyro_unit);
      t.add("groundtruth", "", "reference trajectory in `path`, TUM format (\"\" for none)", &S::groundtruth);
      t.add_enum("point_time", {"auto", "relative", "absolute"},
                 "per-point times in the files: relative to the scan stamp, absolute, or auto-detect", &S::point_time);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    std::error_code ec;
    if (!fs::is_directory(s_.path, ec)) return Status::error(Status::Code::kNotFound, s_.path + ": not a folder (or unreadable)");

    if (Status s = list_scans(); !s) return s;
    if (Status s = read_stamps(); !s) return s;
    if (Status s = read_imu(); !s) return s;
    if (Status s = read_groundtruth(); !s) return s;
    read_metadata();

    info_.num_scans = scan_files_.size();
    double first = scan_stamps_.front(), last = scan_stamps_.back();
    if (!imu_.empty()) {
      first = std::min(first, imu_.front().stamp);
      last = std::max(last, imu_.back().stamp);
    }
    info_.duration = last - first;
    const fs::path map = fs::path(s_.path) / "map.pcd";
    if (fs::exists(map, ec)) info_.map_path = map.string();
    info_.description = "dataset " + s_.path + " (" + std::to_string(scan_files_.size()) + " scans, " +
                        std::to_string(imu_.size()) + " IMU samples" + (reference_.empty() ? "" : ", ground truth") + ")";
    return Status::ok();
  }

  SourceInfo info() const override { return info_; }

  // A folder with dataset.yaml or a scans/ subfolder, read with the default parameters.
  Status inspect(const std::string& path, RecordingSummary& summary) const override {
    std::error_code ec;
    const fs::path dir(path);
    if (!fs::is_directory(dir, ec) || (!fs::exists(dir / "dataset.yaml", ec) && !fs::is_directory(dir / "scans", ec)))
      return Status::error(Status::Code::kUnsupported, path + ": not a dataset folder");
    DatasetSource reader;
    Config params = Config::parse("path: '" + fs::absolute(dir).string() + "'\n", "<tether inspect>");
    params = with_defaults(params, settings_table().table());
    if (Status s = reader.configure(params, {}); !s) return s;

    summary.format = "dataset folder";
    summary.bytes = 0;
    for (const fs::path& f : reader.scan_files_) summary.bytes += fs::file_size(f, ec);
    StreamSummary scans;
    scans.name = fs::relative(reader.scans_dir_, dir, ec).string() + "/";
    scans.type = "scans (" + reader.scan_files_.front().extension().string() + ")";
    scans.count = reader.scan_files_.size();
    scans.first = reader.scan_stamps_.front();
    scans.last = reader.scan_stamps_.back();
    auto first = reader.load_scan(0);
    if (!first) return first.status();
    const PointCloud& cloud = *first;
    std::string channels = std::to_string(cloud.size()) + " points in the first, with x y z";
    if (cloud.has_times()) channels += " t";
    if (cloud.has_intensities()) channels += " intensity";
    if (cloud.has_rings()) channels += " ring";
    scans.details.push_back(channels);
    if (cloud.has_times() && !cloud.times.empty()) {
      const auto [lo, hi] = std::minmax_element(cloud.times.begin(), cloud.times.end());
      char text[96];
      std::snprintf(text, sizeof(text), "per-point time %.1f .. %.1f ms from the scan stamp", 1e3 * *lo, 1e3 * *hi);
      scans.details.push_back(text);
    }
    summary.streams.push_back(std::move(scans));
    if (!reader.imu_.empty()) {
      StreamSummary imu;
      imu.name = reader.s_.imu;
      imu.type = "IMU samples";
      imu.count = reader.imu_.size();
      imu.first = reader.imu_.front().stamp;
      imu.last = reader.imu_.back().stamp;
      summary.streams.push_back(std::move(imu));
    }
    if (!reader.reference_.empty()) {
      StreamSummary ref;
      ref.name = reader.s_.groundtruth;
      ref.type = "reference poses (TUM)";
      ref.count = reader.reference_.size();
      ref.first = reader.reference_.front().stamp;
      ref.last = reader.reference_.back().stamp;
      summary.streams.push_back(std::move(ref));
    }
    if (reader.info_.map_path.empty()) {
      summary.notes.push_back("no map.pcd: the pipeline's map.path must name the prior map");
    } else {
      summary.notes.push_back("prior map " + reader.info_.map_path);
    }
    if (reader.imu_.empty()) summary.notes.push_back("no IMU file: scans only");
    summary.source_yaml = "source:\n  module: dataset\n  path: " + path + "\n";
    return Status::ok();
  }

  Status next(Event& event) override {
    const double inf = std::numeric_limits<double>::infinity();
    const double t_imu = next_imu_ < imu_.size() ? imu_[next_imu_].stamp : inf;
    const double t_scan = next_scan_ < scan_files_.size() ? scan_stamps_[next_scan_] : inf;
    const double t_ref = next_ref_ < reference_.size() ? reference_[next_ref_].stamp : inf;
    if (t_imu == inf && t_scan == inf && t_ref == inf) {
      if (dropped_points_ > 0) {
        spdlog::warn("{}: dropped {} points with non-finite coordinates in all", s_.path, dropped_points_);
      }
      return Status::error(Status::Code::kEndOfStream, "end of dataset");
    }
    // The smallest (stamp, rank) goes first.
    int rank = kImuRank;
    double best = t_imu;
    if (t_scan < best) {
      best = t_scan;
      rank = kScanRank;
    }
    if (t_ref < best) {
      best = t_ref;
      rank = kReferenceRank;
    }

    if (rank == kImuRank) {
      event = imu_[next_imu_++];
    } else if (rank == kReferenceRank) {
      event = reference_[next_ref_++];
    } else {
      auto cloud = load_scan(next_scan_);
      if (!cloud) return cloud.status();
      Scan scan;
      scan.index = next_scan_;
      scan.cloud = std::make_shared<PointCloud>(std::move(*cloud));
      ++next_scan_;
      event = std::move(scan);
    }
    return Status::ok();
  }

 private:
  Status list_scans() {
    fs::path folder = fs::path(s_.path) / s_.scans;
    std::string pattern = "*";
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) {
      if (s_.scans.find_first_of("*?") == std::string::npos) {
        return Status::error(Status::Code::kNotFound, folder.string() + ": no such folder (parameter `scans`)");
      }
      pattern = folder.filename().string();
      folder = folder.parent_path();
    }
    scans_dir_ = folder;
    for (const auto& entry : fs::directory_iterator(folder, ec)) {
      if (entry.is_regular_file() && is_cloud_file(entry.path()) && glob_match(pattern, entry.path().filename().string())) {
        scan_files_.push_back(entry.path());
      }
    }
    if (ec) return Status::error(Status::Code::kIoError, folder.string() + ": cannot list: " + ec.message());
    if (scan_files_.empty()) {
      return Status::error(Status::Code::kNotFound,
                           folder.string() + ": no scan files (.pcd, .ply, .bin) matching '" + pattern + "'");
    }
    std::sort(scan_files_.begin(), scan_files_.end());
    return Status::ok();
  }

  Status read_stamps() {
    std::string stamps = s_.stamps.empty() ? (scans_dir_ / "stamps.txt").string() : (fs::path(s_.path) / s_.stamps).string();
    std::error_code ec;
    if (fs::exists(stamps, ec)) {
      std::ifstream in(stamps);
      std::string line;
      int line_no = 0;
      while (std::getline(in, line)) {
        ++line_no;
        if (line.empty() || line[0] == '#') continue;
        char* end = nullptr;
        const double v = std::strtod(line.c_str(), &end);
        if (end == line.c_str() || !std::isfinite(v)) {
          return Status::error(Status::Code::kParseError,
                               stamps + ":" + std::to_string(line_no) + ": not a stamp: '" + line + "'");
        }
        if (!scan_stamps_.empty() && v <= scan_stamps_.back()) {
          return Status::error(Status::Code::kParseError, stamps + ":" + std::to_string(line_no) + ": stamp does not increase");
        }
        scan_stamps_.push_back(v);
      }
      if (scan_stamps_.size() != scan_files_.size()) {
        return Status::error(Status::Code::kParseError, stamps + ": " + std::to_string(scan_stamps_.size()) + " stamps for " +
                                                            std::to_string(scan_files_.size()) + " scans");
      }
      return Status::ok();
    }
    if (!s_.stamps.empty()) return Status::error(Status::Code::kNotFound, stamps + ": no such file (parameter `stamps`)");
    double stamp = 0.0;
    bool named = true;
    for (const fs::path& f : scan_files_) named = named && stamp_from_name(f, stamp);
    for (std::size_t i = 0; i < scan_files_.size(); ++i) {
      if (named) stamp_from_name(scan_files_[i], stamp);
      scan_stamps_.push_back(named ? stamp : s_.first_stamp + static_cast<double>(i) * s_.scan_period);
    }
    return Status::ok();
  }

  Status read_imu() {
    if (s_.imu.empty()) return Status::ok();
    const std::string path = (fs::path(s_.path) / s_.imu).string();
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      spdlog::warn("{}: no IMU file; the dataset has scans only", path);
      return Status::ok();
    }
    ImuCsvFormat format;
    format.columns = s_.imu_columns;
    format.stamp_scale = s_.imu_stamp_unit == "ns"   ? 1e-9
                         : s_.imu_stamp_unit == "us" ? 1e-6
                         : s_.imu_stamp_unit == "ms" ? 1e-3
                                                     : 1.0;
    format.acc_scale = s_.acc_unit == "g" ? 9.80665 : 1.0;
    format.gyro_scale = s_.gyro_unit == "deg/s" ? M_PI / 180.0 : 1.0;
    auto imu = read_imu_csv(path, format);
    if (!imu) return imu.status();
    imu_ = std::move(*imu);
    return Status::ok();
  }

  Status read_groundtruth() {
    if (s_.groundtruth.empty()) return Status::ok();
    const std::string path = (fs::path(s_.path) / s_.groundtruth).string();
    std::error_code ec;
    if (!fs::exists(path, ec)) return Status::ok();
    auto poses = read_tum(path);
    if (!poses) return poses.status();
    reference_ = std::move(*poses);
    for (std::size_t i = 1; i < reference_.size(); ++i) {
      if (reference_[i].stamp < reference_[i - 1].stamp) {
        return Status::error(Status::Code::kParseError, path + ": stamps go backwards at pose " + std::to_string(i + 1));
      }
    }
    return Status::ok();
  }

  void read_metadata() {
    const fs::path meta = fs::path(s_.path) / "dataset.yaml";
    std::error_code ec;
    if (!fs::exists(meta, ec)) return;
    try {
      const Config c = Config::load_file(meta.string());
      if (c.has("T_imu_lidar")) info_.T_imu_lidar = pose_from_config(c["T_imu_lidar"]);
    } catch (const ConfigError& e) {
      spdlog::warn("{} (ignored)", e.what());
    }
  }

  Result<PointCloud> load_scan(std::size_t i) {
    CloudReadReport report;
    auto cloud = read_point_cloud(scan_files_[i].string(), &report);
    if (!cloud) return cloud.status();
    if (report.dropped_non_finite > 0) {
      if (dropped_points_ == 0) {
        spdlog::warn("{}: dropped {} points with NaN/Inf coordinates (later drops are counted and reported at the end)",
                     scan_files_[i].string(), report.dropped_non_finite);
      }
      dropped_points_ += report.dropped_non_finite;
    }
    cloud->stamp = scan_stamps_[i];
    if (cloud->has_times() && !cloud->times.empty()) {
      bool absolute = s_.point_time == "absolute";
      if (s_.point_time == "auto") {
        // Absolute times sit around the scan stamp; relative ones span one sweep from zero.
        const auto [lo, hi] = std::minmax_element(cloud->times.begin(), cloud->times.end());
        absolute = cloud->stamp > 1.0 && *lo >= cloud->stamp - 1.0 && *hi <= cloud->stamp + 1.0;
      }
      if (absolute) {
        // float32 cannot hold large absolute stamps to sub-millisecond precision: refuse rather than corrupt.
        if (std::abs(cloud->stamp) > 1e4) {
          return Status::error(Status::Code::kUnsupported, scan_files_[i].string() +
                                                               ": absolute per-point times in float32 lose precision at this "
                                                               "stamp; store them relative to the scan stamp");
        }
        for (float& t : cloud->times) t = static_cast<float>(static_cast<double>(t) - cloud->stamp);
      }
    }
    return cloud;
  }

  DatasetSettings s_;
  SourceInfo info_;
  fs::path scans_dir_;
  std::vector<fs::path> scan_files_;
  std::vector<double> scan_stamps_;
  std::vector<ImuSample> imu_;
  std::vector<ReferencePose> reference_;
  std::size_t next_scan_ = 0, next_imu_ = 0, next_ref_ = 0;
  std::size_t dropped_points_ = 0;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Source, tether::DatasetSource, "dataset", "0.1.0",
              "replays a dataset folder: scans, imu.csv, groundtruth.tum, map.pcd")
