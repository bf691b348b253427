// recorder/rosbag2: writes an event stream as a ROS 2 bag in MCAP storage (one .mcap file, the
// rosbag2 default since Iron), without ROS 2: CDR messages as rmw serializes them, with their
// ros2msg schemas, so that Foxglove, `ros2 bag` and source/rosbag2 all read it. The layout is
// recorder/rosbag's: PointCloud2 scans in `point_layout` (compact: a float32 `time` field in
// seconds from the header stamp; or the ROS Ouster or Velodyne driver's point), Imu samples without orientation, Odometry
// reference poses, and the extrinsic as a TFMessage on /tf_static (imu_frame -> lidar_frame). Stamps have whole nanoseconds.
#include "mcap_writer.hpp"

#include <tether/dataset_writer.hpp>
#include <tether/log.hpp>
#include <tether/point_fields.hpp>
#include <tether/recorder.hpp>
#include <tether/settings_table.hpp>
#include <tether/topic_keys.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace tether {
namespace {

/// CDR (XCDR1, little-endian) behind its encapsulation header; primitives aligned to their size,
/// counted from the end of the header.
class CdrWriter {
 public:
  CdrWriter() { out_ = {0x00, 0x01, 0x00, 0x00}; }

  template <typename T>
  CdrWriter& put(T v) {
    align(sizeof(T));
    const std::size_t at = out_.size();
    out_.resize(at + sizeof(T));
    std::memcpy(out_.data() + at, &v, sizeof(T));
    return *this;
  }
  CdrWriter& string(const std::string& s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size() + 1));
    out_.insert(out_.end(), s.begin(), s.end());
    out_.push_back(0);
    return *this;
  }
  /// A sequence<uint8> of `n` bytes; returns where they go (valid until the next call).
  std::uint8_t* bytes(std::size_t n) {
    put<std::uint32_t>(static_cast<std::uint32_t>(n));
    const std::size_t at = out_.size();
    out_.resize(at + n, 0);
    return out_.data() + at;
  }
  CdrWriter& header(std::int32_t sec, std::uint32_t nanosec, const std::string& frame) {
    put<std::int32_t>(sec).put<std::uint32_t>(nanosec);
    return string(frame);
  }
  std::vector<std::uint8_t> take() { return std::move(out_); }

 private:
  void align(std::size_t n) {
    const std::size_t rel = out_.size() - 4;
    if (rel % n) out_.resize(out_.size() + n - rel % n, 0);
  }
  std::vector<std::uint8_t> out_;
};

// The ros2msg schemas: each message's definition, then those of the types it uses.
const std::string kSeparator = "\n================================================================================\n";
const std::string kHeaderDefs = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id" + kSeparator +
                                "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec";
const std::string kVector3Def = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z";
const std::string kQuaternionDef = "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1";
const std::string kPointCloud2Def =
    "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\nuint32 point_step\n"
    "uint32 row_step\nuint8[] data\nbool is_dense" +
    kSeparator + kHeaderDefs + kSeparator +
    "MSG: sensor_msgs/PointField\nuint8 INT8 = 1\nuint8 UINT8 = 2\nuint8 INT16 = 3\nuint8 UINT16 = 4\nuint8 INT32 = 5\n"
    "uint8 UINT32 = 6\nuint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count";
const std::string kImuDef =
    "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n"
    "geometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n"
    "geometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance" +
    kSeparator + kHeaderDefs + kSeparator + kQuaternionDef + kSeparator + kVector3Def;
const std::string kTfMessageDef =
    "geometry_msgs/TransformStamped[] transforms" + kSeparator +
    "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\nTransform transform" + kSeparator +
    kHeaderDefs + kSeparator + "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation" + kSeparator +
    kVector3Def + kSeparator + kQuaternionDef;
const std::string kOdometryDef =
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
    "geometry_msgs/TwistWithCovariance twist" +
    kSeparator + kHeaderDefs + kSeparator + "MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance" +
    kSeparator + "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation" + kSeparator +
    "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z" + kSeparator + kQuaternionDef + kSeparator +
    "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance" + kSeparator +
    "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular" + kSeparator + kVector3Def;

// The QoS that rosbag2 records with each topic (reliable, volatile), for players that replay it;
// /tf_static's is transient local (durability 1), as its publishers offer it.
const std::string kQos =
    "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n"
    "    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false";

const std::string kLatchedQos =
    "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n"
    "    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false";

/// Parameters of recorder/rosbag2: the MCAP file, its chunks, and what it writes (tether/topic_keys.hpp).
struct Rosbag2RecorderSettings : RecorderTopicSettings {
  std::string path;
  std::string compression = "zstd";
  double chunk_mib = 4.0;
};

class Rosbag2Recorder : public Recorder {
 public:
  static const SettingsTable<Rosbag2RecorderSettings>& settings_table() {
    using S = Rosbag2RecorderSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add_output_path("path", "the MCAP file to write (.mcap)", &S::path).required();
      t.add_enum("compression", {"none", "zstd", "lz4"}, "chunk compression", &S::compression);
      t.add("chunk_mib", "MiB", "uncompressed size at which a chunk is closed", &S::chunk_mib).range(0.01, 1024.0);
      add_recorder_topic_keys(t, RosVersion::kRos2);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    layout_ = *point_layout_named(s_.point_layout);  // one of the table's choices
    return Status::ok();
  }

  Status open(const RecordingMetadata& metadata) override {
    metadata_ = metadata;
    std::error_code ec;
    const std::filesystem::path parent = std::filesystem::path(s_.path).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    const mcap::Compression compression = s_.compression == "zstd"  ? mcap::Compression::kZstd
                                          : s_.compression == "lz4" ? mcap::Compression::kLz4
                                                                    : mcap::Compression::kNone;
    if (Status s = writer_.open(s_.path, "ros2", compression, static_cast<std::size_t>(s_.chunk_mib * 1048576.0)); !s) return s;
    const std::map<std::string, std::string> qos = {{"offered_qos_profiles", kQos}};
    points_ = writer_.add_channel(writer_.add_schema("sensor_msgs/msg/PointCloud2", "ros2msg", kPointCloud2Def), s_.points_topic,
                                  "cdr", qos);
    imu_ = writer_.add_channel(writer_.add_schema("sensor_msgs/msg/Imu", "ros2msg", kImuDef), s_.imu_topic, "cdr", qos);
    reference_ =
        writer_.add_channel(writer_.add_schema("nav_msgs/msg/Odometry", "ros2msg", kOdometryDef), s_.reference_topic, "cdr", qos);
    if (!s_.tf_static_topic.empty())
      tf_static_ = writer_.add_channel(writer_.add_schema("tf2_msgs/msg/TFMessage", "ros2msg", kTfMessageDef), s_.tf_static_topic,
                                       "cdr", {{"offered_qos_profiles", kLatchedQos}});
    open_ = true;
    return Status::ok();
  }

  Status write(const Event& event) override {
    if (!open_) return Status::error(Status::Code::kInvalidArgument, s_.path + ": write() before open()");
    const double stamp = stamp_of(event);
    if (!(stamp >= 0.0) || stamp > 2147483647.0)
      return Status::error(Status::Code::kInvalidArgument,
                           s_.path + ": stamp " + std::to_string(stamp) + " s is outside ROS 2 time (0 .. 2^31 s)");
    double whole = std::floor(stamp);
    long long nsec = std::llround((stamp - whole) * 1e9);
    if (nsec >= 1000000000LL) {
      whole += 1.0;
      nsec -= 1000000000LL;
    }
    const auto sec = static_cast<std::int32_t>(whole);
    const auto nanosec = static_cast<std::uint32_t>(nsec);
    const std::uint64_t time_ns = static_cast<std::uint64_t>(sec) * 1000000000ULL + nanosec;
    if (tf_static_ != 0 && !wrote_extrinsic_) {
      if (Status s = writer_.write(tf_static_, time_ns, extrinsic_message(sec, nanosec)); !s) return s;
      wrote_extrinsic_ = true;
    }
    if (const auto* scan = std::get_if<Scan>(&event)) {
      ++counts_.scans;
      counts_.points += scan->cloud->size();
      std::vector<std::uint8_t> message;
      if (Status s = cloud_message(*scan->cloud, sec, nanosec, message); !s) return s;
      return writer_.write(points_, time_ns, message);
    }
    if (const auto* imu = std::get_if<ImuSample>(&event)) {
      ++counts_.imu;
      return writer_.write(imu_, time_ns, imu_message(*imu, sec, nanosec));
    }
    if (const auto* ref = std::get_if<ReferencePose>(&event)) {
      ++counts_.poses;
      return writer_.write(reference_, time_ns, odometry_message(*ref, sec, nanosec));
    }
    ++counts_.skipped;
    return Status::ok();
  }

  Status close() override {
    if (!open_) return Status::ok();
    open_ = false;
    if (counts_.skipped > 0) spdlog::info("{}: {} auxiliary measurements have no place in the bag", s_.path, counts_.skipped);
    return writer_.close();
  }

  std::string path() const override { return s_.path; }
  RecordingCounts counts() const override { return counts_; }

 private:
  Status cloud_message(const PointCloud& cloud, std::int32_t sec, std::uint32_t nanosec,
                       std::vector<std::uint8_t>& message) const {
    const PackedCloud packed = packed_layout(cloud, layout_);
    CdrWriter w;
    w.header(sec, nanosec, s_.lidar_frame);
    w.put<std::uint32_t>(packed.height).put<std::uint32_t>(packed.width);
    w.put<std::uint32_t>(static_cast<std::uint32_t>(packed.fields.size()));
    for (const PointFieldSpec& f : packed.fields)
      w.string(f.name).put<std::uint32_t>(f.offset).put<std::uint8_t>(f.datatype).put<std::uint32_t>(f.count);
    w.put<std::uint8_t>(0).put<std::uint32_t>(packed.point_step).put<std::uint32_t>(packed.row_step);
    std::uint8_t* data = w.bytes(static_cast<std::size_t>(packed.row_step) * packed.height);
    if (Status s = pack_points(cloud, layout_, packed, data, s_.path + ": the scan stamped " + std::to_string(cloud.stamp)); !s)
      return s;
    w.put<std::uint8_t>(1);  // is_dense
    message = w.take();
    return Status::ok();
  }

  std::vector<std::uint8_t> imu_message(const ImuSample& s, std::int32_t sec, std::uint32_t nanosec) const {
    CdrWriter w;
    w.header(sec, nanosec, s_.imu_frame);
    w.put<double>(0.0).put<double>(0.0).put<double>(0.0).put<double>(1.0);
    w.put<double>(-1.0);  // no orientation estimate (REP 145)
    for (int i = 1; i < 9; ++i) w.put<double>(0.0);
    w.put<double>(s.gyro.x()).put<double>(s.gyro.y()).put<double>(s.gyro.z());
    for (int i = 0; i < 9; ++i) w.put<double>(0.0);
    w.put<double>(s.acc.x()).put<double>(s.acc.y()).put<double>(s.acc.z());
    for (int i = 0; i < 9; ++i) w.put<double>(0.0);
    return w.take();
  }

  std::vector<std::uint8_t> extrinsic_message(std::int32_t sec, std::uint32_t nanosec) const {
    CdrWriter w;
    w.put<std::uint32_t>(1);  // one TransformStamped
    w.header(sec, nanosec, s_.imu_frame);
    w.string(s_.lidar_frame);
    const Vector3 t = metadata_.T_imu_lidar.translation();
    const Eigen::Quaterniond q = tum_quaternion(metadata_.T_imu_lidar.linear());
    w.put<double>(t.x()).put<double>(t.y()).put<double>(t.z());
    w.put<double>(q.x()).put<double>(q.y()).put<double>(q.z()).put<double>(q.w());
    return w.take();
  }

  std::vector<std::uint8_t> odometry_message(const ReferencePose& ref, std::int32_t sec, std::uint32_t nanosec) const {
    CdrWriter w;
    w.header(sec, nanosec, s_.world_frame);
    w.string(s_.imu_frame);
    const Vector3 t = ref.T_world_imu.translation();
    const Eigen::Quaterniond q = tum_quaternion(ref.T_world_imu.linear());
    w.put<double>(t.x()).put<double>(t.y()).put<double>(t.z());
    w.put<double>(q.x()).put<double>(q.y()).put<double>(q.z()).put<double>(q.w());
    for (int i = 0; i < 36; ++i) w.put<double>(0.0);
    for (int i = 0; i < 6 + 36; ++i) w.put<double>(0.0);  // twist and its covariance
    return w.take();
  }

  Rosbag2RecorderSettings s_;
  PointLayout layout_ = PointLayout::kCompact;
  RecordingMetadata metadata_;
  mcap::Writer writer_;
  std::uint16_t points_ = 0, imu_ = 0, reference_ = 0, tf_static_ = 0;
  bool open_ = false;
  bool wrote_extrinsic_ = false;
  RecordingCounts counts_;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Recorder, tether::Rosbag2Recorder, "rosbag2", "0.1.0",
              "writes a ROS 2 bag as one MCAP file (CDR, ros2msg schemas): PointCloud2, Imu and Odometry")
