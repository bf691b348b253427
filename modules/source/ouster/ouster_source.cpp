// source/ouster: replays an Ouster capture (pcap or pcapng of the sensor's UDP packets) with its
// metadata JSON, without the vendor's SDK.
//  - Scans: one per frame, batched by frame_id as the SDK does (a frame missing packets keeps
//    its other columns). Points in column order (staggered: column c is measurement id c), beam
//    by beam within a column, zero ranges dropped; in the Ouster sensor frame (`frame: sensor`,
//    what the SDK's XYZ gives) or its lidar frame. Stamp: the frame's earliest column timestamp
//    (the sensor clock, per the sensor's timestamp_mode); per-point time: its column's timestamp
//    minus that. ring: the beam (row 0 is the highest); intensity: reflectivity by default.
//  - IMU: one sample per IMU packet, in the IMU frame, stamped by the packet's gyro_ts (the same
//    clock as the lidar columns; the Ouster ROS driver does the same), g and deg/s converted.
// The events are put in stamp order (a frame is complete only after IMU samples stamped later
// than its first column have arrived).
// Errors: a capture cut short (a killed tcpdump) is warned about with the record and byte offset
// of the cut, and what it holds is used: the frame in progress too, partial. A lidar-port
// datagram of another size than the metadata's packets is an error when it is the first (the
// metadata does not describe the capture), else it is dropped, counted and warned about once.
#include "ouster_packets.hpp"
#include "pcap_reader.hpp"

#include <tether/log.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/settings_table.hpp>
#include <tether/source.hpp>

#include <cmath>
#include <limits>

namespace tether {
namespace {

using namespace ouster;

constexpr double kGravity = 9.80665;  // the standard g the sensor's accelerometer reads in
constexpr double kDegree = 3.14159265358979323846 / 180.0;

struct OusterSettings {
  std::string pcap, metadata;
  int lidar_port = 0, imu_port = 0;
  double start = 0.0, duration = 0.0;
  std::string frame = "sensor";
  std::string intensity = "reflectivity";
  std::string returns = "first";
  bool complete_only = false;
  std::string imu_stamp = "gyro";
  double reorder_window = 0.5;
};

Isometry3 isometry_mm(const Eigen::Matrix4d& T) {
  Isometry3 out = Isometry3::Identity();
  out.linear() = T.topLeftCorner<3, 3>();
  out.translation() = 1e-3 * T.topRightCorner<3, 1>();
  return out;
}

class OusterSource : public Source {
 public:
  static const SettingsTable<OusterSettings>& settings_table() {
    using S = OusterSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add_input_path("pcap", "the capture: pcap or pcapng of the sensor's UDP packets", &S::pcap).required();
      t.add_input_path("metadata",
                       "the sensor metadata JSON; default: the pcap's name with .json, else the .json beside it whose name "
                       "starts the pcap's name, else the only .json beside it",
                       &S::metadata);
      t.add("lidar_port", "", "UDP port of the lidar packets (0: the metadata's udp_port_lidar, else by size)", &S::lidar_port)
          .range(0, 65535);
      t.add("imu_port", "", "UDP port of the IMU packets (0: the metadata's udp_port_imu, else by size; -1: ignore the IMU)",
            &S::imu_port)
          .range(-1, 65535);
      t.add("start", "s", "skip this much after the capture's first packet (sensor clock)", &S::start).at_least(0.0);
      t.add("duration", "s", "read this much from `start` (0: to the end)", &S::duration).at_least(0.0);
      t.add_enum("frame", {"sensor", "lidar"},
                 "frame of the points: the Ouster sensor frame (the SDK's XYZ) or its lidar frame (before "
                 "lidar_to_sensor_transform); T_imu_lidar follows",
                 &S::frame);
      t.add_enum("intensity", {"reflectivity", "signal", "near_ir", "none"},
                 "channel for the points' intensity (signal: not in RNG15_RFL8_NIR8)", &S::intensity);
      t.add_enum("returns", {"first", "second", "both"}, "which returns of a dual-return profile make points", &S::returns);
      t.add("complete_only", "", "drop frames that miss columns of the column_window (a capture's first and last often do)",
            &S::complete_only);
      t.add_enum("imu_stamp", {"gyro", "accel"}, "IMU packet time that stamps the sample (both the lidar's clock)",
                 &S::imu_stamp);
      t.add("reorder_window", "s",
            "how far scans (stamped at their first column, complete at their last) may run behind IMU samples",
            &S::reorder_window)
          .range(0.0, 60.0);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    if (s_.metadata.empty()) {
      auto found = find_metadata_for(s_.pcap);
      if (!found) return found.status();
      s_.metadata = *found;
    }
    auto metadata = read_metadata(s_.metadata);
    if (!metadata) return metadata.status();
    m_ = std::move(*metadata);
    if (Status s = reader_.open(s_.pcap); !s) return s;

    ports_.lidar = s_.lidar_port > 0 ? s_.lidar_port : m_.udp_port_lidar.value_or(0);
    ports_.imu = s_.imu_port != 0 ? s_.imu_port : m_.udp_port_imu.value_or(0);
    if (Status s = choose_fields(); !s) return s;
    batcher_ = std::make_unique<FrameBatcher>(m_, fields_);
    const Eigen::Matrix4d T_sensor_points = s_.frame == "sensor" ? Eigen::Matrix4d::Identity() : m_.T_sensor_lidar;
    lut_ = make_xyz_lut(m_, s_.frame == "sensor" ? m_.T_sensor_lidar : Eigen::Matrix4d::Identity());
    events_ = StampOrderedEvents(s_.reorder_window);

    info_.T_imu_lidar = isometry_mm(m_.T_sensor_imu).inverse() * isometry_mm(T_sensor_points);
    info_.description = "ouster " + s_.pcap + " (" + m_.prod_line + " " + m_.firmware + ", " + m_.lidar_mode + ", " +
                        to_string(m_.profile) + ", lidar " + port_text(ports_.lidar) +
                        (ports_.imu < 0 ? ", no IMU" : ", IMU " + port_text(ports_.imu)) + ", points in the " + s_.frame +
                        " frame)";
    return Status::ok();
  }

  SourceInfo info() const override { return info_; }

  // A pcap or pcapng file, summarized with the metadata JSON found beside it.
  Status inspect(const std::string& path, RecordingSummary& summary) const override {
    const bool pcap = file_starts_with(path, "\xd4\xc3\xb2\xa1") || file_starts_with(path, "\xa1\xb2\xc3\xd4") ||
                      file_starts_with(path, "\x4d\x3c\xb2\xa1") || file_starts_with(path, "\xa1\xb2\x3c\x4d") ||
                      file_starts_with(path, "\x0a\x0d\x0d\x0a");
    if (!pcap) return Status::error(Status::Code::kUnsupported, path + ": not a pcap capture");
    Result<CaptureSummary> capture = summarize_capture(path);
    if (!capture) return capture.status();
    const CaptureSummary& c = *capture;
    summary.format = "Ouster capture (" + c.format + ", " + c.link_type + "): " + c.prod_line + ", firmware " + c.firmware +
                     ", " + c.lidar_mode + ", profile " + c.profile;
    summary.bytes = c.bytes;
    const auto port_name = [](int port) { return port > 0 ? "udp " + std::to_string(port) : std::string("udp (by size)"); };
    StreamSummary lidar;
    lidar.name = port_name(c.lidar_port);
    lidar.type = "lidar packets (" + std::to_string(c.lidar_packet_size) + " bytes)";
    lidar.count = c.lidar_packets;
    lidar.first = c.first_stamp;
    lidar.last = c.last_stamp;
    lidar.details.push_back(std::to_string(c.frames) + " frames (" + std::to_string(c.complete_frames) + " complete) of " +
                            std::to_string(c.columns) + " columns x " + std::to_string(c.rows) + " beams, " +
                            std::to_string(c.columns_per_packet) + " columns a packet");
    summary.streams.push_back(std::move(lidar));
    if (c.imu_packets > 0) {
      StreamSummary imu;
      imu.name = port_name(c.imu_port);
      imu.type = "IMU packets (" + std::to_string(c.imu_packet_size) + " bytes)";
      imu.count = c.imu_packets;
      if (c.imu_rate > 0.0) imu.details.push_back("about " + std::to_string(static_cast<int>(std::lround(c.imu_rate))) + " Hz");
      summary.streams.push_back(std::move(imu));
    }
    for (const auto& [port, sizes] : c.ports) {
      if (port == c.lidar_port || port == c.imu_port) continue;
      for (const auto& [size, count] : sizes) {
        StreamSummary other;
        other.name = "udp " + std::to_string(port);
        other.type = "datagrams (" + std::to_string(size) + " bytes)";
        other.count = count;
        summary.streams.push_back(std::move(other));
      }
    }
    summary.notes.push_back("metadata " + c.metadata);
    if (c.imu_packets == 0) summary.notes.push_back("no IMU packets: the scans alone");
    if (c.wrong_size_lidar > 0)
      summary.notes.push_back(std::to_string(c.wrong_size_lidar) + " lidar-port datagrams of another size are dropped");
    if (c.truncated) summary.notes.push_back("cut short: " + c.truncation);
    summary.source_yaml = "source:\n  module: ouster\n  pcap: " + path + "\n  metadata: " + c.metadata + "\n";
    return Status::ok();
  }

  Status next(Event& event) override {
    while (!events_.ready(exhausted_)) {
      if (exhausted_) break;
      if (Status s = read_more(); !s) return s;
    }
    if (events_.pop(event)) return Status::ok();
    return finish();
  }

 private:
  static std::string port_text(int port) { return port > 0 ? "port " + std::to_string(port) : "by size"; }

  Status choose_fields() {
    const bool dual = m_.profile == Profile::kDualReturn;
    if (!dual && s_.returns != "first")
      spdlog::warn("{}: returns: {} needs a dual-return profile, this one is {}: first returns only", s_.metadata, s_.returns,
                   to_string(m_.profile));
    if (s_.returns != "second" || !dual) ranges_.push_back({Field::kRange, Field::kReflectivity, Field::kSignal});
    if (dual && s_.returns != "first") ranges_.push_back({Field::kRange2, Field::kReflectivity2, Field::kSignal2});
    for (auto& r : ranges_) {
      fields_.push_back(r.range);
      if (s_.intensity == "reflectivity")
        r.intensity = r.reflectivity;
      else if (s_.intensity == "signal")
        r.intensity = r.signal;
      else if (s_.intensity == "near_ir")
        r.intensity = Field::kNearIr;
      if (s_.intensity != "none") {
        if (PacketFormat::make(m_).find(r.intensity) == nullptr)
          return Status::error(Status::Code::kInvalidArgument, "intensity: " + s_.intensity + " is not in the " +
                                                                   to_string(m_.profile) + " profile (" + s_.metadata + ")");
        fields_.push_back(r.intensity);
      }
    }
    return Status::ok();
  }

  bool in_time(double stamp) const {
    return stamp >= t0_ + s_.start && (s_.duration <= 0.0 || stamp <= t0_ + s_.start + s_.duration);
  }

  // Reads capture records until an event is pushed or the capture ends.
  Status read_more() {
    const std::size_t before = pushed_;
    while (pushed_ == before && !exhausted_) {
      UdpDatagram d;
      const Status s = reader_.next(d);
      if (s.code() == Status::Code::kEndOfStream) {
        end_of_capture();
        break;
      }
      if (!s) {
        if (!reader_.truncated()) return s;
        spdlog::warn("{} (what came before is used)", s.message());
        end_of_capture();
        break;
      }
      ++port_sizes_[{d.dst_port, d.size}];
      switch (classify(ports_, batcher_->format().lidar_packet_size, d.dst_port, d.size)) {
        case PacketKind::kLidar:
          if (Status l = lidar_packet(d); !l) return l;
          break;
        case PacketKind::kImu: imu_packet(d); break;
        case PacketKind::kLidarWrongSize:
          if (Status w = wrong_size(d); !w) return w;
          break;
        case PacketKind::kImuWrongSize:
          if (wrong_imu_++ == 0)
            spdlog::warn(
                "{}: record {} at byte {}: a {}-byte datagram on IMU port {} (IMU packets have {}): dropped, "
                "as any more",
                s_.pcap, d.record, d.offset, d.size, ports_.imu, PacketFormat::kImuPacketSize);
          break;
        case PacketKind::kOther: break;
      }
    }
    return Status::ok();
  }

  Status wrong_size(const UdpDatagram& d) {
    const PacketFormat& f = batcher_->format();
    if (lidar_packets_ == 0)  // nothing has fitted: the metadata is not this capture's
      return Status::error(Status::Code::kParseError,
                           s_.pcap + ": record " + std::to_string(d.record) + " at byte " + std::to_string(d.offset) + ": a " +
                               std::to_string(d.size) + "-byte datagram on lidar port " + std::to_string(ports_.lidar) +
                               ", but " + s_.metadata + " (profile " + to_string(m_.profile) + ", pixels_per_column " +
                               std::to_string(m_.pixels_per_column) + ", columns_per_packet " +
                               std::to_string(m_.columns_per_packet) + ") makes lidar packets of " +
                               std::to_string(f.lidar_packet_size) + " bytes: the metadata does not describe this capture");
    if (wrong_lidar_++ == 0)
      spdlog::warn(
          "{}: record {} at byte {}: a {}-byte datagram on lidar port {} (lidar packets have {}): dropped, as any "
          "more",
          s_.pcap, d.record, d.offset, d.size, ports_.lidar, f.lidar_packet_size);
    return Status::ok();
  }

  Status lidar_packet(const UdpDatagram& d) {
    const PacketFormat& f = batcher_->format();
    ++lidar_packets_;
    if (m_.init_id && !f.legacy() && f.init_id(d.data) != *m_.init_id && init_mismatch_++ == 0)
      spdlog::warn(
          "{}: record {} at byte {}: the packet's initialization id {} is not the metadata's {} ({}): the "
          "metadata may come from another start of the sensor",
          s_.pcap, d.record, d.offset, f.init_id(d.data), *m_.init_id, s_.metadata);
    if (std::isnan(t0_)) {
      for (int c = 0; c < f.columns_per_packet; ++c) {
        const std::uint8_t* col = f.column(d.data, c);
        if (PacketFormat::column_valid(f.column_status(col))) {
          t0_ = 1e-9 * static_cast<double>(f.column_timestamp(col));
          break;
        }
      }
    }
    if (past_end(f.column_timestamp(f.column(d.data, 0)))) return Status::ok();
    if (batcher_->add(d.data, done_)) push_frame(done_);
    return Status::ok();
  }

  void imu_packet(const UdpDatagram& d) {
    if (ports_.imu < 0) return;
    ++imu_packets_;
    ImuPacket p;
    decode_imu(d.data, d.size, p);
    ImuSample sample;
    sample.stamp = 1e-9 * static_cast<double>(s_.imu_stamp == "gyro" ? p.gyro_ts : p.accel_ts);
    if (std::isnan(t0_)) t0_ = sample.stamp;
    for (int i = 0; i < 3; ++i) {
      sample.acc[i] = kGravity * static_cast<double>(p.acc_g[static_cast<std::size_t>(i)]);
      sample.gyro[i] = kDegree * static_cast<double>(p.gyro_dps[static_cast<std::size_t>(i)]);
    }
    if (!sample.acc.allFinite() || !sample.gyro.allFinite()) {
      if (bad_imu_++ == 0)
        spdlog::warn("{}: record {} at byte {}: non-finite IMU sample dropped, as any more", s_.pcap, d.record, d.offset);
      return;
    }
    if (past_end(s_.imu_stamp == "gyro" ? p.gyro_ts : p.accel_ts) || !in_time(sample.stamp)) return;
    events_.push(sample);
    ++pushed_;
  }

  // Once packets are later than the end by more than the reorder window, nothing else can come.
  bool past_end(std::uint64_t stamp_ns) {
    if (s_.duration <= 0.0 || std::isnan(t0_)) return false;
    if (1e-9 * static_cast<double>(stamp_ns) > t0_ + s_.start + s_.duration + s_.reorder_window) exhausted_ = true;
    return exhausted_;
  }

  void end_of_capture() {
    exhausted_ = true;
    if (batcher_->flush(done_)) push_frame(done_);
  }

  void push_frame(const LidarFrame& frame) {
    const std::uint64_t stamp_ns = frame.first_timestamp();
    if (frame.filled_columns == 0 || stamp_ns == 0) {
      ++empty_frames_;
      return;
    }
    if (!frame.complete(m_.column_window)) {
      ++incomplete_frames_;
      if (s_.complete_only) return;
    }
    const double stamp = 1e-9 * static_cast<double>(stamp_ns);
    if (!in_time(stamp)) return;
    auto cloud = std::make_shared<PointCloud>();
    cloud->stamp = stamp;
    const bool with_intensity = s_.intensity != "none";
    std::size_t capacity = 0;  // the points with a return
    for (const auto& r : ranges_)
      for (std::uint32_t mm : frame.find(r.range)->values) capacity += mm != 0;
    cloud->points.reserve(capacity);
    cloud->times.reserve(capacity);
    cloud->rings.reserve(capacity);
    if (with_intensity) cloud->intensities.reserve(capacity);
    const int w = frame.width;
    for (const auto& r : ranges_) {
      const FieldImage* range = frame.find(r.range);
      const FieldImage* intensity = with_intensity ? frame.find(r.intensity) : nullptr;
      for (int c = 0; c < w; ++c) {
        if (!PacketFormat::column_valid(frame.status[static_cast<std::size_t>(c)])) continue;
        const auto dt = static_cast<float>(1e-9 * static_cast<double>(frame.timestamp[static_cast<std::size_t>(c)] - stamp_ns));
        for (int row = 0; row < frame.height; ++row) {
          const std::size_t i = static_cast<std::size_t>(row) * w + c;  // the image's index
          const std::uint32_t mm = range->values[i];
          if (mm == 0) continue;                                                   // no return
          const std::size_t l = static_cast<std::size_t>(c) * frame.height + row;  // the table's
          const Eigen::Vector3d p = 1e-3 * (lut_.direction[l] * static_cast<double>(mm) + lut_.offset[l]);
          cloud->points.push_back(p.cast<float>());
          cloud->times.push_back(dt);
          cloud->rings.push_back(static_cast<std::uint16_t>(row));
          if (intensity != nullptr) cloud->intensities.push_back(static_cast<float>(intensity->values[i]));
        }
      }
    }
    Scan scan;
    scan.cloud = std::move(cloud);
    events_.push(std::move(scan));
    ++pushed_;
    ++scans_;
  }

  Status finish() {
    if (!warned_at_end_) {
      warned_at_end_ = true;
      const BatchStats& b = batcher_->stats();
      if (b.reordered_packets > 0)
        spdlog::warn("{}: dropped {} lidar packets that came after their frame had closed", s_.pcap, b.reordered_packets);
      if (b.out_of_range_columns > 0)
        spdlog::warn("{}: dropped {} columns with a measurement id past columns_per_frame {}", s_.pcap, b.out_of_range_columns,
                     m_.columns_per_frame);
      if (incomplete_frames_ > 0)
        spdlog::info("{}: {} frame{} missed columns{}", s_.pcap, incomplete_frames_, incomplete_frames_ > 1 ? "s" : "",
                     s_.complete_only ? " (dropped: complete_only)" : "");
      if (wrong_lidar_ > 0) spdlog::warn("{}: dropped {} lidar-port datagrams of the wrong size in all", s_.pcap, wrong_lidar_);
      if (events_.late() > 0)
        spdlog::warn("{}: dropped {} events that came more than reorder_window {:.2f} s late", s_.pcap, events_.late(),
                     s_.reorder_window);
      if (ports_.imu >= 0 && imu_packets_ == 0)
        spdlog::warn("{}: no IMU packets ({} bytes on {}): scans only", s_.pcap, PacketFormat::kImuPacketSize,
                     port_text(ports_.imu));
      if (reader_.stats().lost_fragments > 0)
        spdlog::warn("{}: {} IP fragments of datagrams that were never completed", s_.pcap, reader_.stats().lost_fragments);
    }
    if (lidar_packets_ == 0) return no_lidar_packets();
    return Status::error(Status::Code::kEndOfStream, "end of capture");
  }

  // Says which ports had what, so that a capture on other ports is one setting away.
  Status no_lidar_packets() {
    const std::size_t size = batcher_->format().lidar_packet_size;
    std::string seen;
    for (const auto& [key, count] : port_sizes_) {
      if (seen.size() > 300) break;
      seen += (seen.empty() ? "" : ", ") + std::to_string(count) + " of " + std::to_string(key.second) + " bytes on port " +
              std::to_string(key.first);
    }
    return Status::error(Status::Code::kParseError, s_.pcap + ": no lidar packets (" + std::to_string(size) + " bytes, from " +
                                                        s_.metadata + ") on " + port_text(ports_.lidar) + "; the capture holds " +
                                                        (seen.empty() ? std::string("no UDP datagrams") : seen));
  }

  struct Returns {
    Field range, reflectivity, signal;
    Field intensity = Field::kReflectivity;
  };

  OusterSettings s_;
  SensorMetadata m_;
  PcapReader reader_;
  PortChoice ports_;
  std::vector<Returns> ranges_;
  std::vector<Field> fields_;
  std::unique_ptr<FrameBatcher> batcher_;
  XyzLut lut_;
  LidarFrame done_;  ///< the frame last closed; its buffers take the next one
  StampOrderedEvents events_{0.5};
  SourceInfo info_;
  std::map<std::pair<int, std::size_t>, std::size_t> port_sizes_;
  double t0_ = std::numeric_limits<double>::quiet_NaN();
  bool exhausted_ = false, warned_at_end_ = false;
  std::size_t pushed_ = 0, scans_ = 0, lidar_packets_ = 0, imu_packets_ = 0;
  std::size_t wrong_lidar_ = 0, wrong_imu_ = 0, bad_imu_ = 0, init_mismatch_ = 0, empty_frames_ = 0, incomplete_frames_ = 0;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Source, tether::OusterSource, "ouster", "0.1.0",
              "replays an Ouster capture (pcap/pcapng + metadata JSON) without the Ouster SDK: scans and IMU")
