// sink/jsonl: one JSON object per frame, on one line, to a file, to stdout, or as one UDP datagram
// per frame: for whatever is not ROS (a web dashboard, a logger, another process on the robot).
//
//   {"index": 41, "stamp": 4.1, "status": "tracking_on_map",
//    "position": [x, y, z], "orientation": [qx, qy, qz, qw],        T_world_imu: metres, Hamilton xyzw
//    "covariance": [36 numbers],                                    row-major 6x6, see below; null: unknown
//    "velocity": [vx, vy, vz], "acc_bias": [...], "gyro_bias": [...],   world frame m/s; m/s^2; rad/s
//    "points": 1510, "frame_ms": 21.4,                              points after preprocessing; compute time
//    "inlier_share": 0.93, "latency_ms": 23.0, "dropped_scans": 0}  map inliers / points; receipt to
//                                                                   output; front-end drops so far
//
// A no_scans line (the lidar silent for live.scan_timeout) carries the last frame's state and
// "points": 0: a report, not a new estimate.
// The covariance is the pose's in its tangent [omega; v] acting on the right (T_true = T * Exp(xi),
// rad^2 and m^2: rotation first, then translation in the IMU frame), as the window computes it.
// Numbers are written in the shortest form that reads back to the same double. A file line goes
// to the kernel as soon as it is made (tether/line_file.hpp), as sink/trajectory does.
#include <tether/line_file.hpp>
#include <tether/log.hpp>
#include <tether/settings_table.hpp>
#include <tether/sink.hpp>

#include <nlohmann/json.hpp>

#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace tether {
namespace {

struct JsonlSettings {
  std::string path = "frames.jsonl";  ///< "-": stdout; relative paths go into the run's output folder
  std::string udp;                    ///< host:port: one datagram per frame instead of a file
  bool include_initializing = false;
};

class JsonlSink : public Sink {
 public:
  static const SettingsTable<JsonlSettings>& settings_table() {
    using S = JsonlSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      // Relative to the run's output folder (LineFile::create), not to the pipeline file.
      t.add_output_path_as_written("path", "output file (\"-\": stdout); relative paths go into the run's output folder",
                                   &S::path);
      t.add("udp", "", "host:port to send each frame to as one UDP datagram, instead of the file (\"\": none)", &S::udp);
      t.add("include_initializing", "", "also write frames that have no pose yet", &S::include_initializing);
      return t;
    }();
    return table;
  }

  ~JsonlSink() override {
    if (socket_ >= 0) ::close(socket_);
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    if (!s_.udp.empty()) return open_udp();
    auto file = LineFile::create(s_.path, context.output_dir);
    if (!file) return file.status();
    file_ = std::move(*file);
    return Status::ok();
  }

  Status write(const FrameOutput& frame) override {
    if (frame.status == TrackingStatus::kInitializing && !s_.include_initializing) return Status::ok();
    std::string line = to_json(frame).dump();
    if (socket_ >= 0) {
      // A datagram that is lost or refused (nobody listening yet) is the network's business: a
      // robot's localization does not stop for its dashboard. The first failure is logged.
      if (::send(socket_, line.data(), line.size(), 0) < 0 && errno != ECONNREFUSED && !warned_) {
        warned_ = true;
        spdlog::warn("{}: send failed: {} (frames keep being sent; this is not logged again)", where_, std::strerror(errno));
      }
      return Status::ok();
    }
    return file_.write_line(std::move(line));
  }

  Status finish() override {
    if (socket_ >= 0) ::close(socket_);
    socket_ = -1;
    return file_.close();
  }

  static nlohmann::json to_json(const FrameOutput& frame) {
    const auto vec = [](const Vector3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
    const Eigen::Quaterniond q(frame.T_world_imu.linear());
    nlohmann::json j;
    j["index"] = frame.index;
    j["stamp"] = frame.stamp;
    j["status"] = to_string(frame.status);
    j["position"] = vec(frame.T_world_imu.translation());
    j["orientation"] = {q.x(), q.y(), q.z(), q.w()};
    if (frame.covariance.isZero(0.0)) {
      j["covariance"] = nullptr;
    } else {
      nlohmann::json c = nlohmann::json::array();
      for (int r = 0; r < 6; ++r)
        for (int k = 0; k < 6; ++k) c.push_back(frame.covariance(r, k));
      j["covariance"] = c;
    }
    j["velocity"] = vec(frame.v_world);
    j["acc_bias"] = vec(frame.acc_bias);
    j["gyro_bias"] = vec(frame.gyro_bias);
    j["points"] = frame.num_points;
    j["frame_ms"] = frame.timings.total_ms;
    j["inlier_share"] = frame.map_inlier_share;
    j["latency_ms"] = frame.latency_ms;
    j["dropped_scans"] = frame.dropped_scans;
    return j;
  }

 private:
  Status open_udp() {
    const std::size_t colon = s_.udp.rfind(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == s_.udp.size())
      return Status::error(Status::Code::kInvalidArgument, "udp: '" + s_.udp + "' is not host:port (127.0.0.1:9870, say)");
    const std::string host = s_.udp.substr(0, colon), port = s_.udp.substr(colon + 1);
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* found = nullptr;
    if (const int rc = ::getaddrinfo(host.c_str(), port.c_str(), &hints, &found); rc != 0)
      return Status::error(Status::Code::kInvalidArgument, "udp: " + s_.udp + ": " + ::gai_strerror(rc));
    Status status = Status::error(Status::Code::kIoError, "udp: " + s_.udp + ": no address to send to");
    for (addrinfo* a = found; a != nullptr; a = a->ai_next) {
      const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
      if (fd < 0) continue;
      if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) {  // a UDP connect only fixes where datagrams go
        socket_ = fd;
        status = Status::ok();
        break;
      }
      status = Status::error(Status::Code::kIoError, "udp: " + s_.udp + ": " + std::strerror(errno));
      ::close(fd);
    }
    ::freeaddrinfo(found);
    where_ = "udp " + s_.udp;
    return status;
  }

  JsonlSettings s_;
  LineFile file_;
  std::string where_;  ///< "udp host:port"
  int socket_ = -1;
  bool warned_ = false;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Sink, tether::JsonlSink, "jsonl", "0.1.0",
              "writes one JSON object per frame (pose, covariance, velocity, biases, status) to a file, stdout or UDP")
