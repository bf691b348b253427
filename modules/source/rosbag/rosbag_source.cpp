// source/rosbag: replays a ROS 1 bag (format 2.0: uncompressed, bz2 or lz4 chunks) without a ROS
// installation: bag_reader.hpp reads the file, ros1_messages.hpp the messages.
//
//  - points: sensor_msgs/PointCloud2, x y z (float32 or float64), intensity (or reflectivity),
//    ring, and the per-point time of the common drivers, turned into seconds relative to the
//    header stamp: `t` (Ouster, uint32 ns), `time` (Velodyne, float32 s), `offset_time` (Livox,
//    uint32 ns), `timestamp` (Hesai and Livox, float64 s, absolute). A field whose values are
//    absolute (epoch-like) is made relative to the header stamp.
//  - IMU: sensor_msgs/Imu; the accelerometer in m/s^2 or, as some drivers publish, in g.
//  - reference (optional): nav_msgs/Odometry or geometry_msgs/PoseStamped, read as the IMU's pose
//    in the world.
//  - the extrinsic: when /tf_static (tf2_msgs/TFMessage) connects the IMU's frame_id to the
//    clouds', SourceInfo::T_imu_lidar is that transform (a pipeline's `extrinsics` still wins).
// Messages are read in record time order, as rosbag::View gives them; a cloud's bytes are decoded
// where they lie in the reader's chunk buffer, never copied.
// Every event carries its message's header stamp. A bag is ordered by receive time, so a small
// reorder buffer (`reorder_window` seconds of header time) puts the events in stamp order; what comes
// later than that is dropped and counted.
#include "bag_reader.hpp"
#include "ros1_messages.hpp"

#include <tether/io.hpp>
#include <tether/log.hpp>
#include <tether/point_fields.hpp>
#include <tether/recorded_events.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/settings_table.hpp>
#include <tether/source.hpp>
#include <tether/topic_keys.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace tether {
namespace {

/// Parameters of source/rosbag: the bag, and how its topics are read (tether/topic_keys.hpp).
struct RosbagSettings : RecordedTopicSettings {
  std::string path;
};

constexpr const char* kPointCloud2 = ros1::kPointCloud2.name;
constexpr const char* kImu = ros1::kImu.name;
constexpr const char* kOdometry = ros1::kOdometry.name;
constexpr const char* kPoseStamped = ros1::kPoseStamped.name;
constexpr const char* kTfMessage = ros1::kTfMessage.name;

constexpr std::uint64_t kNsPerSecond = 1000000000u;

/// A record time [ns] in seconds, as ros::Time::toSec computes it.
double seconds(std::uint64_t ns) {
  return ros1::stamp_seconds(static_cast<std::uint32_t>(ns / kNsPerSecond), static_cast<std::uint32_t>(ns % kNsPerSecond));
}

/// [ns] of a duration [s] >= 0, rounded as ros::Duration(double) does; saturates past any bag's times.
std::uint64_t duration_ns(double s) {
  if (!(s < 4294967296.0)) return std::numeric_limits<std::uint64_t>::max() / 2;  // beyond ros::Time's uint32 seconds
  const double whole = std::floor(s);
  return static_cast<std::uint64_t>(whole) * kNsPerSecond + static_cast<std::uint64_t>(std::llround((s - whole) * 1e9));
}

bool is_a(const ros1::Connection& c, const ros1::MessageType& type) { return ros1::is_a(c.type, c.md5sum, type); }

class RosbagSource : public Source {
 public:
  static const SettingsTable<RosbagSettings>& settings_table() {
    using S = RosbagSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add_input_path("path", "ROS 1 bag (.bag, format 2.0; uncompressed, bz2 or lz4 chunks)", &S::path).required();
      add_recorded_topic_keys(t, RosVersion::kRos1);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    try {
      if (Status s = bag_.open(s_.path); !s) return s;
      warn_left_out(bag_);
      return select_topics();
    } catch (const std::exception& e) {  // what the reader did not foresee (std::bad_alloc and the like)
      return Status::error(Status::Code::kIoError, s_.path + ": " + e.what());
    }
  }

  SourceInfo info() const override { return info_; }

  Status inspect(const std::string& path, RecordingSummary& summary) const override {
    if (!file_starts_with(path, "#ROSBAG V")) return Status::error(Status::Code::kUnsupported, path + ": not a ROS 1 bag");
    try {
      return describe_bag(path, summary);
    } catch (const std::exception& e) {
      return Status::error(Status::Code::kIoError, path + ": " + e.what());
    }
  }

  Status next(Event& event) override {
    try {
      if (Status s = fill(); !s) return s;
    } catch (const std::exception& e) {  // what the reader did not foresee (std::bad_alloc and the like)
      return Status::error(Status::Code::kIoError, s_.path + ": message " + std::to_string(message_index_) + ": " + e.what());
    }
    if (events_.pop(event)) return Status::ok();
    return events_.end();
  }

 private:
  /// rosbag_storage said so, once per message, on the console.
  static void warn_left_out(const ros1::BagReader& bag) {
    if (bag.left_out_at_zero() > 0)
      spdlog::warn("{}: {} messages recorded at time 0 (before ros::TIME_MIN) left out, as rosbag leaves them out", bag.path(),
                   bag.left_out_at_zero());
  }

  /// The topics that have messages, each with its first (`first`) or last connection's type: a
  /// topic recorded with several types has that one, and messages of another type on it are an
  /// error when read.
  static std::map<std::string, std::string> topic_types(const ros1::BagReader& bag, bool first) {
    std::map<std::string, std::string> topics;
    for (const ros1::Connection& c : bag.connections()) {
      if (c.count == 0) continue;
      if (first) {
        topics.emplace(c.topic, c.type);
      } else {
        topics[c.topic] = c.type;
      }
    }
    return topics;
  }

  static Status describe_bag(const std::string& path, RecordingSummary& summary) {
    ros1::BagReader bag;
    if (Status s = bag.open(path); !s) return s;
    summary.bytes = file_size(path);
    const std::map<std::string, std::string> topics = topic_types(bag, false);
    summary.format = "ROS 1 bag v2.0";
    std::vector<std::string> clouds, imus, references;
    for (const auto& [topic, type] : topics) {
      StreamSummary stream;
      stream.name = topic;
      stream.type = type;
      std::uint64_t first = std::numeric_limits<std::uint64_t>::max(), last = 0;
      for (const ros1::Connection& c : bag.connections()) {
        if (c.topic != topic || c.count == 0) continue;
        stream.count += c.count;
        first = std::min(first, c.first_ns);
        last = std::max(last, c.last_ns);
      }
      if (stream.count > 0) {
        stream.first = seconds(first);
        stream.last = seconds(last);
      }
      if (type == kPointCloud2) {
        clouds.push_back(topic);
        ros1::BagReader::Query query = bag.query({topic});
        ros1::MessageView m;
        if (Status s = bag.next(query, m); !s && s.code() != Status::Code::kEndOfStream) {
          return s;
        } else if (s && is_a(*m.connection, ros1::kPointCloud2)) {
          PackedCloud packed;
          std::string frame;
          try {
            ros1::MessageReader r(m.data, m.size);
            ros1::read_point_cloud(r, packed, &frame);
          } catch (const ros1::MessageError& e) {
            return Status::error(Status::Code::kParseError, path + ": " + topic + " message 1: " + e.what());
          }
          stream.details = describe_packed_cloud(packed, {});
          stream.details.push_back("header stamp " + std::to_string(packed.stamp) + " s, frame '" + frame + "'");
        }
      } else if (type == kImu) {
        imus.push_back(topic);
        std::vector<double> norms;
        if (Status s = first_acc_norms(bag, topic, 0, std::numeric_limits<std::uint64_t>::max(), norms); !s) return s;
        if (accelerometer_scale(std::move(norms)) != 1.0)
          stream.details.push_back("the accelerometer reads about 1 at its start: in g (acc_unit: auto takes it so)");
      } else if (type == kOdometry || type == kPoseStamped) {
        references.push_back(topic);
      }
      summary.streams.push_back(std::move(stream));
    }
    summary.notes = recording_notes(clouds, imus, references);
    if (bag.left_out_at_zero() > 0)
      summary.notes.push_back(std::to_string(bag.left_out_at_zero()) +
                              " messages recorded at time 0 (before ros::TIME_MIN) are left out, as rosbag leaves them out");
    if (topics.count("/tf_static") && topics.at("/tf_static") == kTfMessage) {
      StaticTransforms tf;
      if (Status s = static_transforms(bag, "/tf_static", tf); !s) return s;
      for (const std::string& line : tf.describe()) summary.notes.push_back("static transform " + line);
    }
    std::string yaml = "source:\n  module: rosbag\n  path: " + path + "\n";
    if (clouds.size() > 1) yaml += "  points_topic: " + clouds.front() + "\n";
    if (imus.size() > 1) yaml += "  imu_topic: " + imus.front() + "\n";
    if (!references.empty()) yaml += "  reference_topic: " + references.front() + "\n";
    summary.source_yaml = clouds.empty() ? "" : yaml;
    return Status::ok();
  }

  Status select_topics() {
    const std::map<std::string, std::string> topics = topic_types(bag_, true);
    if (bag_.message_count() == 0) return Status::error(Status::Code::kInsufficientData, s_.path + ": the bag holds no messages");
    if (Status s = choose_topic(topics, {kPointCloud2}, "points_topic", s_.path, s_.points_topic, true); !s) return s;
    if (s_.imu_topic == "none") {
      s_.imu_topic.clear();
    } else if (Status s = choose_topic(topics, {kImu}, "imu_topic", s_.path, s_.imu_topic, false); !s) {
      return s;
    }
    if (!s_.reference_topic.empty()) {
      if (Status s =
              choose_topic(topics, {kOdometry, kPoseStamped, kTfMessage}, "reference_topic", s_.path, s_.reference_topic, true);
          !s)
        return s;
      if (topics.at(s_.reference_topic) == kTfMessage && s_.reference_frame.empty())
        return Status::error(Status::Code::kInvalidArgument,
                             s_.path + ": reference_topic " + s_.reference_topic +
                                 " is a tf2_msgs/TFMessage: reference_frame must name the child frame whose pose it is "
                                 "(base_link, say)");
    }
    const std::uint64_t begin = bag_.first_ns() + duration_ns(s_.start);
    const std::uint64_t bag_end = bag_.last_ns();
    if (begin > bag_end)
      return Status::error(Status::Code::kInvalidArgument, s_.path + ": start " + std::to_string(s_.start) +
                                                               " s is after the bag's end (" +
                                                               std::to_string(seconds(bag_end - bag_.first_ns())) + " s)");
    const std::uint64_t end = s_.duration > 0.0 ? std::min(bag_end, begin + duration_ns(s_.duration)) : bag_end;
    std::vector<std::string> wanted = {s_.points_topic};
    if (!s_.imu_topic.empty()) wanted.push_back(s_.imu_topic);
    if (!s_.reference_topic.empty()) wanted.push_back(s_.reference_topic);
    query_ = bag_.query(wanted, begin, end);
    events_ = RecordedEvents(s_, s_.path);  // with the topics chosen
    if (Status s = decide_acc_scale(begin, end); !s) return s;

    if (Status s = read_extrinsic(topics); !s) return s;
    const std::size_t scans = bag_.query({s_.points_topic}, begin, end).size();
    info_.num_scans = scans;
    info_.duration = seconds(end - begin);
    info_.description = "rosbag " + s_.path + " (" + std::to_string(scans) + " scans on " + s_.points_topic +
                        (s_.imu_topic.empty() ? ", no IMU" : ", IMU on " + s_.imu_topic) +
                        (s_.reference_topic.empty() ? "" : ", reference on " + s_.reference_topic) + ")";
    if (s_.imu_topic.empty()) spdlog::warn("{}: no sensor_msgs/Imu topic: scans only", s_.path);
    return Status::ok();
  }

  static Status static_transforms(ros1::BagReader& bag, const std::string& topic, StaticTransforms& tf) {
    ros1::BagReader::Query query = bag.query({topic});
    for (ros1::MessageView m;;) {
      if (Status s = bag.next(query, m); !s) return s.code() == Status::Code::kEndOfStream ? Status::ok() : s;
      if (!is_a(*m.connection, ros1::kTfMessage)) continue;  // no transforms from it
      std::vector<StampedTransform> transforms;
      try {
        ros1::MessageReader r(m.data, m.size);
        transforms = ros1::read_transforms(r);
      } catch (const ros1::MessageError&) {  // not a TFMessage after all: no transforms from it
        continue;
      }
      for (const StampedTransform& t : transforms) {
        if (t.T_parent_child.matrix().allFinite()) tf.add(t.parent, t.child, t.T_parent_child);
      }
    }
  }

  /// The frame_id of the topic's first message ("" when it does not read as a `type`).
  template <typename Read>
  static Status first_frame(ros1::BagReader& bag, const std::string& topic, const ros1::MessageType& type, Read read,
                            std::string& frame) {
    ros1::BagReader::Query query = bag.query({topic});
    ros1::MessageView m;
    if (Status s = bag.next(query, m); !s) return s.code() == Status::Code::kEndOfStream ? Status::ok() : s;
    if (!is_a(*m.connection, type)) return Status::ok();
    try {
      ros1::MessageReader r(m.data, m.size);
      read(r, frame);
    } catch (const ros1::MessageError&) {  // an error once convert() reaches it
      frame.clear();
    }
    return Status::ok();
  }

  // The clouds' frame seen from the IMU's, when the bag's static transforms connect them.
  Status read_extrinsic(const std::map<std::string, std::string>& topics) {
    if (s_.tf_static_topic.empty() || s_.imu_topic.empty()) return Status::ok();
    const auto it = topics.find(s_.tf_static_topic);
    if (it == topics.end() || it->second != kTfMessage) return Status::ok();
    StaticTransforms tf;
    std::string lidar, imu;
    if (Status s = static_transforms(bag_, s_.tf_static_topic, tf); !s) return s;
    const auto cloud_frame = [](ros1::MessageReader& r, std::string& frame) {
      PackedCloud packed;
      ros1::read_point_cloud(r, packed, &frame);
    };
    const auto imu_frame = [](ros1::MessageReader& r, std::string& frame) { ros1::read_imu(r, &frame); };
    if (Status s = first_frame(bag_, s_.points_topic, ros1::kPointCloud2, cloud_frame, lidar); !s) return s;
    if (Status s = first_frame(bag_, s_.imu_topic, ros1::kImu, imu_frame, imu); !s) return s;
    events_.set_frames(std::move(tf), imu);
    events_.take_extrinsic(lidar, info_);
    return Status::ok();
  }

  // Drivers that publish the accelerometer in g (Livox among them) read about 1 at rest.
  Status decide_acc_scale(std::uint64_t begin, std::uint64_t end) {
    if (s_.acc_unit != "auto" || s_.imu_topic.empty()) return Status::ok();
    std::vector<double> norms;
    if (Status s = first_acc_norms(bag_, s_.imu_topic, begin, end, norms); !s) return s;
    events_.set_acc_scale(norms);
    return Status::ok();
  }

  static Status first_acc_norms(ros1::BagReader& bag, const std::string& topic, std::uint64_t begin, std::uint64_t end,
                                std::vector<double>& norms) {
    ros1::BagReader::Query query = bag.query({topic}, begin, end);
    for (ros1::MessageView m; norms.size() < kAccelerometerUnitSamples;) {
      if (Status s = bag.next(query, m); !s) return s.code() == Status::Code::kEndOfStream ? Status::ok() : s;
      if (!is_a(*m.connection, ros1::kImu)) continue;  // not an Imu: an error once convert() reaches it
      ImuSample sample;
      try {
        ros1::MessageReader r(m.data, m.size);
        sample = ros1::read_imu(r);
      } catch (const ros1::MessageError&) {
        continue;
      }
      const Vector3& a = sample.acc;
      const double norm = std::sqrt(a.x() * a.x() + a.y() * a.y() + a.z() * a.z());
      if (std::isfinite(norm)) norms.push_back(norm);  // a NaN would break nth_element's ordering
    }
    return Status::ok();
  }

  // Reads bag messages until the earliest pending event cannot be overtaken any more: a message
  // stamped reorder_window later than it has been read (header stamps, not the bag's receive
  // times, which may be on another clock).
  Status fill() {
    while (!events_.ready()) {
      ros1::MessageView m;
      if (Status s = bag_.next(query_, m); !s) return s.code() == Status::Code::kEndOfStream ? Status::ok() : s;
      ++message_index_;
      try {
        if (Status s = convert(m); !s) return s;
      } catch (const ros1::MessageError& e) {  // bytes that are not what their connection says
        return Status::error(Status::Code::kParseError, s_.path + ": " + m.connection->topic + " message " +
                                                            std::to_string(message_index_) + " does not deserialize as a " +
                                                            m.connection->type + ": " + e.what());
      }
    }
    return Status::ok();
  }

  Status convert(const ros1::MessageView& m) {
    const ros1::Connection& c = *m.connection;
    const std::string& topic = c.topic;
    const std::string where = s_.path + ": " + topic + " message " + std::to_string(message_index_);
    // A topic recorded with several types, or a message definition that changed.
    const auto not_a = [&](const ros1::MessageType& type) {
      if (c.type == type.name)
        return Status::error(Status::Code::kParseError, where + " is a " + c.type + " of another definition (md5sum " + c.md5sum +
                                                            ", not " + type.md5sum + ")");
      return Status::error(Status::Code::kParseError, where + " is a " + c.type + ", not a " + type.name);
    };
    ros1::MessageReader r(m.data, m.size);
    if (topic == s_.points_topic) {
      if (!is_a(c, ros1::kPointCloud2)) return not_a(ros1::kPointCloud2);
      ros1::read_point_cloud(r, packed_);
      return events_.add_cloud(packed_, where);
    }
    if (topic == s_.imu_topic) {
      if (!is_a(c, ros1::kImu)) return not_a(ros1::kImu);
      events_.add_imu(ros1::read_imu(r), where);
    } else if (topic == s_.reference_topic) {
      if (c.type == kTfMessage) {
        if (!is_a(c, ros1::kTfMessage)) return not_a(ros1::kTfMessage);
        events_.add_reference_transforms(ros1::read_transforms(r), where);
        return Status::ok();
      }
      const bool odometry = c.type == kOdometry;
      if (!is_a(c, odometry ? ros1::kOdometry : ros1::kPoseStamped))
        return not_a(odometry ? ros1::kOdometry : ros1::kPoseStamped);
      std::string child;
      const ReferencePose ref = ros1::read_reference(r, odometry, &child);
      events_.add_reference(ref, child, where);
    }
    return Status::ok();
  }

  RosbagSettings s_;
  RecordedEvents events_;
  SourceInfo info_;
  ros1::BagReader bag_;
  ros1::BagReader::Query query_;  ///< the messages next() reads
  PackedCloud packed_;            ///< the cloud being decoded (its fields keep their capacity)
  std::size_t message_index_ = 0;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Source, tether::RosbagSource, "rosbag", "0.1.0",
              "replays a ROS 1 bag: PointCloud2, Imu and an optional Odometry/PoseStamped reference")
