// source/rosbag2: replays a ROS 2 bag without a ROS 2 installation: the bag folder (its
// metadata.yaml names the storage and the files, split bags included) or one .db3 / .mcap file.
// Messages are CDR as rmw writes them (cdr.hpp):
//  - points: sensor_msgs/msg/PointCloud2, decoded by the SDK's decode_packed_cloud (the drivers'
//    per-point time fields, as in source/rosbag);
//  - IMU: sensor_msgs/msg/Imu (accelerometer in m/s^2 or, recognised at rest, in g);
//  - reference (optional): nav_msgs/msg/Odometry or geometry_msgs/msg/PoseStamped.
// Events carry header stamps, put in stamp order across topics by a reorder buffer as in
// source/rosbag.
#include "cdr.hpp"
#include "messages.hpp"
#include "storage.hpp"

#include <tether/config.hpp>
#include <tether/log.hpp>
#include <tether/point_fields.hpp>
#include <tether/recorded_events.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/settings_table.hpp>
#include <tether/source.hpp>
#include <tether/topic_keys.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>

namespace fs = std::filesystem;

namespace tether {
namespace {

using ros2::CdrReader;

constexpr const char* kPointCloud2 = "sensor_msgs/msg/PointCloud2";
constexpr const char* kImu = "sensor_msgs/msg/Imu";
constexpr const char* kOdometry = "nav_msgs/msg/Odometry";
constexpr const char* kPoseStamped = "geometry_msgs/msg/PoseStamped";
constexpr const char* kTfMessage = "tf2_msgs/msg/TFMessage";  // /tf_static, and /tf as a reference

/// Parameters of source/rosbag2: the bag, and how its topics are read (tether/topic_keys.hpp).
struct Rosbag2Settings : RecordedTopicSettings {
  std::string path;
};

/// What a storage file starts with.
constexpr const char kMcapMagic[] = "\x89MCAP0\r\n";
constexpr const char kSqliteMagic[] = "SQLite format 3";

class Rosbag2Source : public Source {
 public:
  static const SettingsTable<Rosbag2Settings>& settings_table() {
    using S = Rosbag2Settings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add_input_path("path", "ROS 2 bag folder (with metadata.yaml), or one .db3 or .mcap file", &S::path).required();
      add_recorded_topic_keys(t, RosVersion::kRos2);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    try {
      if (Status s = list_files(s_.path, files_); !s) return s;
    } catch (const ConfigError& e) {  // metadata.yaml
      return Status::error(Status::Code::kParseError, e.what());
    }
    if (Status s = open_file(0); !s) return s;
    if (Status s = select_topics(); !s) return s;
    return Status::ok();
  }

  SourceInfo info() const override { return info_; }

  Status inspect(const std::string& path, RecordingSummary& summary) const override {
    std::error_code ec;
    const bool folder = fs::is_directory(path, ec);
    if (folder ? !fs::exists(fs::path(path) / "metadata.yaml", ec)
               : !file_starts_with(path, kMcapMagic) && !file_starts_with(path, kSqliteMagic))
      return Status::error(Status::Code::kUnsupported, path + ": not a ROS 2 bag");
    std::vector<std::string> files;
    try {
      if (Status s = list_files(path, files); !s) return s;
    } catch (const ConfigError& e) {
      return Status::error(Status::Code::kParseError, e.what());
    }
    return describe_bag(path, files, summary);
  }

  Status next(Event& event) override {
    if (Status s = fill(); !s) return s;
    if (events_.pop(event)) return Status::ok();
    return events_.end();
  }

 private:
  // The storage files: a folder's metadata.yaml lists them (split bags), else the one file.
  static Status list_files(const std::string& path, std::vector<std::string>& files) {
    std::error_code ec;
    if (!fs::is_directory(path, ec)) {
      files = {path};
      return Status::ok();
    }
    const fs::path metadata = fs::path(path) / "metadata.yaml";
    if (fs::exists(metadata, ec)) {
      const Config info = Config::load_file(metadata.string())["rosbag2_bagfile_information"];
      const Config paths = info["relative_file_paths"];
      for (std::size_t i = 0; i < paths.size(); ++i) files.push_back((fs::path(path) / paths[i].as<std::string>()).string());
      if (files.empty())
        return Status::error(Status::Code::kParseError,
                             metadata.string() + ": rosbag2_bagfile_information.relative_file_paths is empty");
      return Status::ok();
    }
    for (const auto& entry : fs::directory_iterator(path, ec)) {  // a folder without metadata.yaml
      const std::string ext = entry.path().extension().string();
      if (ext == ".db3" || ext == ".mcap") files.push_back(entry.path().string());
    }
    std::sort(files.begin(), files.end());
    if (files.empty())
      return Status::error(Status::Code::kNotFound, path + ": no metadata.yaml and no .db3 or .mcap file in the folder");
    return Status::ok();
  }

  Status open_file(std::size_t i) {
    auto opened = ros2::open_storage(files_[i]);
    if (!opened) return opened.status();
    storage_ = std::move(*opened);
    file_ = i;
    if (!wanted_.empty()) storage_->select(wanted_);
    return Status::ok();
  }

  Status select_topics() {
    if (Status s = choose_topic(storage_->topics(), {kPointCloud2}, "points_topic", s_.path, s_.points_topic, true); !s) return s;
    if (s_.imu_topic == "none")
      s_.imu_topic.clear();
    else if (Status s = choose_topic(storage_->topics(), {kImu}, "imu_topic", s_.path, s_.imu_topic, false); !s)
      return s;
    if (!s_.reference_topic.empty()) {
      if (Status s = choose_topic(storage_->topics(), {kOdometry, kPoseStamped, kTfMessage}, "reference_topic", s_.path,
                                  s_.reference_topic, true);
          !s)
        return s;
      if (storage_->topics().at(s_.reference_topic) == kTfMessage && s_.reference_frame.empty())
        return Status::error(Status::Code::kInvalidArgument,
                             s_.path + ": reference_topic " + s_.reference_topic +
                                 " is a tf2_msgs/msg/TFMessage: reference_frame must name the child frame whose pose it is "
                                 "(base_link, say)");
    }
    wanted_ = {s_.points_topic};
    if (!s_.imu_topic.empty()) wanted_.push_back(s_.imu_topic);
    if (!s_.reference_topic.empty()) wanted_.push_back(s_.reference_topic);
    storage_->select(wanted_);
    events_ = RecordedEvents(s_, s_.path);  // with the topics chosen
    if (Status s = read_bag_start(); !s) return s;
    info_.description = "rosbag2 " + s_.path + " (" + std::to_string(files_.size()) + " file" + (files_.size() > 1 ? "s" : "") +
                        ", scans on " + s_.points_topic + (s_.imu_topic.empty() ? ", no IMU" : ", IMU on " + s_.imu_topic) +
                        (s_.reference_topic.empty() ? "" : ", reference on " + s_.reference_topic) + ")";
    if (s_.imu_topic.empty()) spdlog::warn("{}: no sensor_msgs/msg/Imu topic: scans only", s_.path);
    return Status::ok();
  }

  // Reads until the earliest pending event cannot be overtaken any more.
  Status fill() {
    while (!exhausted_) {
      if (events_.ready()) break;
      ros2::RawMessage m;
      const Status s = storage_->next(m);
      if (s.code() == Status::Code::kEndOfStream) {
        if (file_ + 1 < files_.size()) {
          if (Status o = open_file(file_ + 1); !o) return o;
          continue;
        }
        exhausted_ = true;
        break;
      }
      if (!s) return s;
      const double t = 1e-9 * static_cast<double>(m.log_time_ns);
      if (std::isnan(first_time_)) first_time_ = t;
      if (t < first_time_ + s_.start) continue;
      if (s_.duration > 0.0 && t > first_time_ + s_.start + s_.duration) {
        exhausted_ = true;
        break;
      }
      ++message_index_;
      try {
        if (Status c = convert(m); !c) return c;
      } catch (const ros2::CdrError& e) {
        return Status::error(Status::Code::kParseError,
                             files_[file_] + ": " + m.topic + " message " + std::to_string(message_index_) + ": " + e.what());
      }
    }
    return Status::ok();
  }

  Status convert(const ros2::RawMessage& m) {
    const std::string where = files_[file_] + ": " + m.topic + " message " + std::to_string(message_index_);
    const std::string& expected = storage_->topics().at(m.topic);
    if (m.type != expected)  // a topic recorded with several types
      return Status::error(Status::Code::kParseError, where + " is a " + m.type + ", not a " + expected);
    CdrReader r(m.data, m.size);
    if (m.topic == s_.points_topic) {
      PackedCloud packed;
      ros2::read_point_cloud(r, packed);
      return events_.add_cloud(packed, where);
    }
    if (m.topic == s_.imu_topic) {
      events_.add_imu(ros2::read_imu(r), where);
    } else if (m.topic == s_.reference_topic) {
      if (m.type == kTfMessage) {
        events_.add_reference_transforms(ros2::read_transforms(r), where);
        return Status::ok();
      }
      std::string child;
      const ReferencePose ref = ros2::read_reference(r, m.type == kOdometry, &child);
      events_.add_reference(ref, child, where);
    }
    return Status::ok();
  }

  /// What the start of a bag tells before its events are read.
  struct BagStart {
    std::vector<double> acc_norms;  ///< of the first IMU samples
    std::string lidar_frame, imu_frame;
    StaticTransforms tf;
  };

  /// Reads the start of the first file with a second reader: the first kAccelerometerUnitSamples
  /// IMU samples, the first cloud's and IMU sample's frame_id, and the static transforms that
  /// come within a second of the first cloud (recorders latch /tf_static at the start).
  static Status read_start(const std::string& file, const std::map<std::string, std::string>& topics, const std::string& points,
                           const std::string& imu, const std::string& tf_topic, BagStart& start) {
    auto opened = ros2::open_storage(file);
    if (!opened) return opened.status();
    ros2::StorageReader& storage = **opened;
    std::vector<std::string> wanted = {points};
    if (!imu.empty()) wanted.push_back(imu);
    const auto tf_it = topics.find(tf_topic);
    const bool with_tf = !tf_topic.empty() && tf_it != topics.end() && tf_it->second == kTfMessage;
    if (with_tf) wanted.push_back(tf_topic);
    storage.select(wanted);
    std::optional<std::uint64_t> first_cloud;
    ros2::RawMessage m;
    for (;;) {
      const bool imu_done = imu.empty() || (start.acc_norms.size() >= kAccelerometerUnitSamples && !start.imu_frame.empty());
      const bool tf_done = !with_tf || (first_cloud && m.log_time_ns > *first_cloud + 1000000000ULL);
      if (imu_done && tf_done && first_cloud) break;
      const Status s = storage.next(m);
      if (s.code() == Status::Code::kEndOfStream) break;
      if (!s) return s;
      // A message that does not read as its topic's type is left to the reading proper, which
      // names it; this look ahead only takes what reads.
      const auto type = topics.find(m.topic);
      if (type == topics.end() || m.type != type->second) continue;
      try {
        CdrReader r(m.data, m.size);
        if (m.topic == points && !first_cloud) {
          first_cloud = m.log_time_ns;
          r.i32();
          r.u32();
          start.lidar_frame = r.string();
        } else if (m.topic == imu) {
          CdrReader frame(m.data, m.size);
          frame.i32();
          frame.u32();
          if (start.imu_frame.empty()) start.imu_frame = frame.string();
          const ImuSample sample = ros2::read_imu(r);
          if (sample.acc.allFinite() && start.acc_norms.size() < kAccelerometerUnitSamples)
            start.acc_norms.push_back(sample.acc.norm());
        } else if (m.topic == tf_topic) {
          ros2::read_tf_message(r, start.tf);
        }
      } catch (const ros2::CdrError&) {
        continue;
      }
    }
    return Status::ok();
  }

  // A driver in g reads about 1 at rest, one in m/s^2 about 9.8; the extrinsic from /tf_static.
  Status read_bag_start() {
    BagStart start;
    if (Status s = read_start(files_[0], storage_->topics(), s_.points_topic, s_.imu_topic, s_.tf_static_topic, start); !s)
      return s;
    events_.set_acc_scale(start.acc_norms);
    const bool with_tf = !start.tf.empty();
    events_.set_frames(std::move(start.tf), start.imu_frame);
    if (with_tf && !s_.imu_topic.empty()) events_.take_extrinsic(start.lidar_frame, info_);
    return Status::ok();
  }

  // Every message is read: counts and time spans per topic, and the first cloud's layout.
  static Status describe_bag(const std::string& path, const std::vector<std::string>& files, RecordingSummary& summary) {
    std::map<std::string, StreamSummary> streams;
    std::map<std::string, std::vector<double>> norms;
    StaticTransforms tf;
    for (const std::string& file : files) {
      auto opened = ros2::open_storage(file);
      if (!opened) return opened.status();
      ros2::StorageReader& storage = **opened;
      std::vector<std::string> all;
      for (const auto& [topic, type] : storage.topics()) {
        all.push_back(topic);
        StreamSummary& st = streams[topic];
        st.name = topic;
        st.type = type;
      }
      storage.select(all);
      ros2::RawMessage m;
      while (true) {
        const Status s = storage.next(m);
        if (s.code() == Status::Code::kEndOfStream) break;
        if (!s) return s;
        StreamSummary& st = streams[m.topic];
        const double t = 1e-9 * static_cast<double>(m.log_time_ns);
        st.first = st.first ? std::min(*st.first, t) : t;
        st.last = st.last ? std::max(*st.last, t) : t;
        ++st.count;
        try {
          CdrReader r(m.data, m.size);
          if (m.type != st.type) {
            st.details.push_back("message " + std::to_string(st.count) + " is a " + m.type);
          } else if (st.type == kPointCloud2 && st.details.empty()) {
            PackedCloud packed;
            ros2::read_point_cloud(r, packed);
            st.details = describe_packed_cloud(packed, {});
          } else if (st.type == kTfMessage && m.topic == "/tf_static") {
            ros2::read_tf_message(r, tf);
          } else if (st.type == kImu && norms[m.topic].size() < kAccelerometerUnitSamples) {
            const ImuSample sample = ros2::read_imu(r);
            if (sample.acc.allFinite()) norms[m.topic].push_back(sample.acc.norm());
          }
        } catch (const ros2::CdrError& e) {
          return Status::error(Status::Code::kParseError,
                               file + ": " + m.topic + " message " + std::to_string(st.count) + ": " + e.what());
        }
      }
    }
    std::vector<std::string> clouds, imus, references;
    for (auto& [topic, st] : streams) {
      if (st.type == kPointCloud2) clouds.push_back(topic);
      if (st.type == kOdometry || st.type == kPoseStamped) references.push_back(topic);
      if (st.type == kImu) {
        imus.push_back(topic);
        if (accelerometer_scale(norms[topic]) != 1.0)
          st.details.push_back("the accelerometer reads about 1 at its start: in g (acc_unit: auto takes it so)");
      }
      summary.streams.push_back(st);
    }
    const std::string& first = files.front();
    const char* storage = file_starts_with(first, kMcapMagic) ? "MCAP" : "SQLite 3";
    summary.format =
        std::string("ROS 2 bag, ") + storage + ", " + std::to_string(files.size()) + " file" + (files.size() > 1 ? "s" : "");
    summary.bytes = file_size(path);
    summary.notes = recording_notes(clouds, imus, references);
    for (const std::string& line : tf.describe()) summary.notes.push_back("static transform " + line);
    std::string yaml = "source:\n  module: rosbag2\n  path: " + path + "\n";
    if (clouds.size() > 1) yaml += "  points_topic: " + clouds.front() + "\n";
    if (imus.size() > 1) yaml += "  imu_topic: " + imus.front() + "\n";
    if (!references.empty()) yaml += "  reference_topic: " + references.front() + "\n";
    summary.source_yaml = clouds.empty() ? "" : yaml;
    return Status::ok();
  }

  Rosbag2Settings s_;
  RecordedEvents events_;
  SourceInfo info_;
  std::vector<std::string> files_;
  std::size_t file_ = 0;
  std::unique_ptr<ros2::StorageReader> storage_;
  std::vector<std::string> wanted_;
  bool exhausted_ = false;
  double first_time_ = std::numeric_limits<double>::quiet_NaN();
  std::size_t message_index_ = 0;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Source, tether::Rosbag2Source, "rosbag2", "0.1.0",
              "replays a ROS 2 bag (SQLite 3 or MCAP) without ROS 2: PointCloud2, Imu, optional Odometry/PoseStamped")
