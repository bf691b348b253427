// sink/foxglove: a live view of tether in the Foxglove app. A Foxglove WebSocket protocol server
// (subprotocol foxglove.websocket.v1, the one foxglove_bridge speaks) on ws://host:port, with
// JSON messages in Foxglove's well-known schemas so that the app's 3D panel draws them:
//
//   /map         foxglove.PointCloud      the prior map, voxel-downsampled to map_leaf; sent once to
//                                         every subscriber (its stamp is the first frame's)
//   /scan        foxglove.PointCloud      the frame's preprocessed scan (FrameOutput::cloud), points in
//                                         the IMU frame placed in map_frame by the cloud's pose
//                                         (T_world_imu), at most scan_max_points of them
//   /pose        foxglove.PoseInFrame     T_world_imu in map_frame
//   /trajectory  foxglove.PosesInFrame    the path so far, one pose per trajectory_step metres
//   /tf          foxglove.FrameTransform  map_frame -> base_frame (the IMU frame): T_world_imu
//   /status      tether.Status            status, points, covariance (and its sigmas), timings
//   /covariance  foxglove.SceneUpdate     the position's 3-sigma ellipsoid at the pose (frames with a
//                                         covariance)
//
// /pose, /tf and /scan carry the frames with a new estimate (not initializing, not no_scans),
// as the trajectory file does; /status carries every frame. Every frame is preceded by a time
// message (capability `time`): the app's clock follows the data's stamps. A new subscriber gets the latest
// message of its channel at once (the map, the path, the pose...).
//
// Threading: write() runs on the pipeline thread and only enqueues (websocket_server.hpp): a slow
// client loses old scans and paths (droppable), never the map, poses, TF or status, and never
// blocks the pipeline. The server thread handles subscriptions.
#include "schemas.hpp"
#include "websocket_server.hpp"

#include <tether/log.hpp>
#include <tether/settings_table.hpp>
#include <tether/sink.hpp>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

namespace tether {
namespace {

using foxglove::ClientId;
using Json = nlohmann::json;

struct FoxgloveSettings {
  std::string host = "127.0.0.1";        ///< address to listen on; 0.0.0.0: every interface
  int port = 8765;                       ///< 0: any free port (logged, and written to port_file)
  std::string port_file;                 ///< file to write the port to once listening ("": none)
  std::string map_frame = "map";         ///< frame of the map, poses and the trajectory
  std::string base_frame = "base_link";  ///< name of the IMU frame in /tf
  double map_leaf = 0.2;                 ///< [m] voxel edge for the /map downsampling; 0: every point
  int scan_max_points = 50000;           ///< /scan keeps at most this many points (evenly spread)
  double trajectory_step = 0.05;         ///< [m] a path pose every this far
  double trajectory_period = 1.0;        ///< [s] data time between /trajectory messages
  double wait_for_client = 0.0;          ///< [s] before the first frame, wait this long for a subscriber; 0: never
  double linger = 0.0;                   ///< [s] keep serving this long after the run's end
  double queue_mb = 64.0;                ///< [MB] per-client queue before scans are dropped
};

enum Channel : int { kMap = 0, kScan, kPose, kTrajectory, kTf, kStatus, kCovariance, kNumChannels };

struct ChannelInfo {
  const char* topic;
  const char* schema_name;
  const char* schema;
  bool droppable;
};

const std::array<ChannelInfo, kNumChannels>& channels() {
  static const std::array<ChannelInfo, kNumChannels> table = {{
      {"/map", "foxglove.PointCloud", foxglove::schemas::kPointCloud, false},
      {"/scan", "foxglove.PointCloud", foxglove::schemas::kPointCloud, true},
      {"/pose", "foxglove.PoseInFrame", foxglove::schemas::kPoseInFrame, false},
      {"/trajectory", "foxglove.PosesInFrame", foxglove::schemas::kPosesInFrame, true},
      {"/tf", "foxglove.FrameTransform", foxglove::schemas::kFrameTransform, false},
      {"/status", "tether.Status", foxglove::schemas::kStatus, false},
      {"/covariance", "foxglove.SceneUpdate", foxglove::schemas::kSceneUpdate, false},
  }};
  return table;
}
constexpr std::uint32_t channel_id(int channel) { return static_cast<std::uint32_t>(channel) + 1; }

std::uint64_t to_ns(double stamp) { return stamp > 0.0 ? static_cast<std::uint64_t>(std::llround(stamp * 1e9)) : 0; }

Json time_json(std::uint64_t ns) { return {{"sec", ns / 1000000000ull}, {"nsec", ns % 1000000000ull}}; }

Json pose_json(const Isometry3& T) {
  const Eigen::Quaterniond q(T.rotation());
  const Vector3 t = T.translation();
  return {{"position", {{"x", t.x()}, {"y", t.y()}, {"z", t.z()}}},
          {"orientation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}};
}

/// A foxglove.PointCloud of `idx` (every point when empty) of `cloud`: float32 x, y, z (+ intensity).
Json point_cloud_json(std::uint64_t ns, const std::string& frame, const Isometry3& pose, const PointCloud& cloud,
                      const std::vector<std::size_t>* idx) {
  const bool intensity = cloud.has_intensities();
  const std::size_t stride = intensity ? 16 : 12;
  const std::size_t n = idx ? idx->size() : cloud.size();
  std::string data(n * stride, '\0');
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = idx ? (*idx)[k] : k;
    std::memcpy(&data[k * stride], cloud.points[i].data(), 12);  // x86/ARM: float32 little-endian
    if (intensity) std::memcpy(&data[k * stride + 12], &cloud.intensities[i], 4);
  }
  Json fields = Json::array({{{"name", "x"}, {"offset", 0}, {"type", 7}},
                             {{"name", "y"}, {"offset", 4}, {"type", 7}},
                             {{"name", "z"}, {"offset", 8}, {"type", 7}}});
  if (intensity) fields.push_back({{"name", "intensity"}, {"offset", 12}, {"type", 7}});
  return {{"timestamp", time_json(ns)},  {"frame_id", frame},
          {"pose", pose_json(pose)},     {"point_stride", stride},
          {"fields", std::move(fields)}, {"data", foxglove::base64_encode(data.data(), data.size())}};
}

/// The position's 3-sigma ellipsoid as a foxglove.SceneUpdate sphere in `frame`. The covariance's
/// translation block is in the IMU frame (the tangent acts on the right): R * Sigma * R^T in the world.
Json covariance_json(std::uint64_t ns, const std::string& frame, const Isometry3& T_world_imu, const Matrix6& covariance) {
  const Matrix3 R = T_world_imu.rotation();
  const Matrix3 sigma_world = R * covariance.bottomRightCorner<3, 3>() * R.transpose();
  const Eigen::SelfAdjointEigenSolver<Matrix3> eig(0.5 * (sigma_world + sigma_world.transpose()));
  Matrix3 axes = eig.eigenvectors();
  if (axes.determinant() < 0.0) axes.col(2) = -axes.col(2);  // a rotation, not a reflection
  Isometry3 pose = Isometry3::Identity();
  pose.linear() = axes;
  pose.translation() = T_world_imu.translation();
  const Vector3 size = 6.0 * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // diameters: 2 x 3 sigma
  Json sphere{{"pose", pose_json(pose)},
              {"size", {{"x", size.x()}, {"y", size.y()}, {"z", size.z()}}},
              {"color", {{"r", 1.0}, {"g", 0.84}, {"b", 0.04}, {"a", 0.35}}}};
  const Json none = Json::array();
  Json entity{{"timestamp", time_json(ns)},
              {"frame_id", frame},
              {"id", "position_covariance"},
              {"lifetime", {{"sec", 0}, {"nsec", 0}}},
              {"frame_locked", false},
              {"metadata", none},
              {"arrows", none},
              {"cubes", none},
              {"spheres", Json::array({std::move(sphere)})},
              {"cylinders", none},
              {"lines", none},
              {"triangles", none},
              {"texts", none},
              {"models", none}};
  return {{"deletions", none}, {"entities", Json::array({std::move(entity)})}};
}

/// Centroids of the occupied voxels of edge `leaf`, in the order the voxels are first met.
PointCloud voxel_downsample(const PointCloud& in, double leaf) {
  struct Key {
    std::int64_t x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return static_cast<std::size_t>(k.x * 73856093) ^ static_cast<std::size_t>(k.y * 19349663) ^
             static_cast<std::size_t>(k.z * 83492791);
    }
  };
  std::unordered_map<Key, std::size_t, KeyHash> index;
  std::vector<Eigen::Vector3d> sum;
  std::vector<double> intensity;
  std::vector<std::size_t> count;
  index.reserve(in.size() / 4 + 16);
  for (std::size_t i = 0; i < in.size(); ++i) {
    const Eigen::Vector3f& p = in.points[i];
    const Key key{static_cast<std::int64_t>(std::floor(static_cast<double>(p.x()) / leaf)),
                  static_cast<std::int64_t>(std::floor(static_cast<double>(p.y()) / leaf)),
                  static_cast<std::int64_t>(std::floor(static_cast<double>(p.z()) / leaf))};
    const auto [it, fresh] = index.emplace(key, sum.size());
    if (fresh) {
      sum.emplace_back(Eigen::Vector3d::Zero());
      intensity.push_back(0.0);
      count.push_back(0);
    }
    sum[it->second] += p.cast<double>();
    if (in.has_intensities()) intensity[it->second] += in.intensities[i];
    ++count[it->second];
  }
  PointCloud out;
  out.stamp = in.stamp;
  out.points.reserve(sum.size());
  for (std::size_t v = 0; v < sum.size(); ++v) {
    out.points.push_back((sum[v] / static_cast<double>(count[v])).cast<float>());
    if (in.has_intensities()) out.intensities.push_back(static_cast<float>(intensity[v] / static_cast<double>(count[v])));
  }
  return out;
}

class FoxgloveSink : public Sink {
 public:
  static const SettingsTable<FoxgloveSettings>& settings_table() {
    using S = FoxgloveSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("host", "", "address to listen on (0.0.0.0: every interface)", &S::host);
      t.add("port", "", "TCP port of ws://host:port (0: any free port, logged and written to port_file)", &S::port)
          .range(0, 65535);
      t.add_output_path_as_written("port_file", "file to write the port to once listening; relative: in the run's output folder",
                                   &S::port_file);
      t.add("map_frame", "", "frame of the map, the poses and the trajectory", &S::map_frame);
      t.add("base_frame", "", "name given to the IMU frame in /tf (map_frame -> base_frame)", &S::base_frame);
      t.add("map_leaf", "m", "voxel edge the map is downsampled to for /map (0: every point)", &S::map_leaf).range(0.0, 100.0);
      t.add("scan_max_points", "", "most points of a /scan message (evenly spread over the scan)", &S::scan_max_points)
          .at_least(1);
      t.add("trajectory_step", "m", "distance between the poses of /trajectory", &S::trajectory_step).range(0.0, 1000.0);
      t.add("trajectory_period", "s", "data time between /trajectory messages (0: every frame)", &S::trajectory_period)
          .range(0.0, 3600.0);
      t.add("wait_for_client", "s",
            "before the first frame, wait up to this long for a client to subscribe (an offline replay is then seen "
            "whole); 0: never wait",
            &S::wait_for_client)
          .range(0.0, 3600.0);
      t.add("linger", "s", "keep serving this long after the run's end (new clients still get the map and the path)", &S::linger)
          .range(0.0, 86400.0);
      t.add("queue_mb", "MB", "per-client send queue beyond which a slow client loses old scans", &S::queue_mb)
          .range(0.1, 4096.0);
      return t;
    }();
    return table;
  }

  ~FoxgloveSink() override {
    if (server_) server_->stop(0.0);
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    stop_ = context.stop;
    foxglove::WebSocketOptions options;
    options.host = s_.host;
    options.port = s_.port;
    options.subprotocol = "foxglove.websocket.v1";
    options.max_queue_bytes = static_cast<std::size_t>(s_.queue_mb * 1024.0 * 1024.0);
    options.max_message_bytes = 1u << 20;  // clients only subscribe and unsubscribe here
    foxglove::WebSocketHandlers handlers;
    handlers.on_open = [this](ClientId c) { on_open(c); };
    handlers.on_text = [this](ClientId c, const std::string& text) { on_text(c, text); };
    handlers.on_binary = [this](ClientId c, const std::string&) {
      send_status(c, 1, "binary client messages are not supported");
    };
    handlers.on_close = [this](ClientId c) { on_close(c); };
    server_ = std::make_unique<foxglove::WebSocketServer>(options, std::move(handlers));
    std::string error;
    if (!server_->start(&error)) {
      server_.reset();
      return Status::error(Status::Code::kIoError, "host/port: cannot listen on " + error);
    }
    spdlog::info("foxglove: listening on ws://{}:{} (open it in the Foxglove app: Open connection, Foxglove WebSocket)", s_.host,
                 server_->port());
    if (!s_.port_file.empty()) {
      std::filesystem::path path = s_.port_file;
      if (path.is_relative() && !context.output_dir.empty()) path = std::filesystem::path(context.output_dir) / path;
      const std::filesystem::path partial = path.string() + ".partial";
      {
        std::ofstream out(partial, std::ios::trunc);
        out << server_->port() << "\n";
        if (!out) return Status::error(Status::Code::kIoError, "port_file: " + partial.string() + ": cannot write");
      }
      std::error_code ec;
      std::filesystem::rename(partial, path, ec);  // whole or absent, for whoever polls for it
      if (ec) return Status::error(Status::Code::kIoError, "port_file: " + path.string() + ": " + ec.message());
    }
    return Status::ok();
  }

  bool ok() const override { return server_ != nullptr; }
  bool wants_map() const override { return true; }

  Status set_map(const PointCloudConstPtr& map) override {
    if (!map) return Status::ok();
    map_ = s_.map_leaf > 0.0 ? std::make_shared<const PointCloud>(voxel_downsample(*map, s_.map_leaf)) : map;
    spdlog::info("foxglove: /map has {} points ({} in the map, {} m voxels)", map_->size(), map->size(), s_.map_leaf);
    return Status::ok();
  }

  Status write(const FrameOutput& frame) override {
    if (!server_) return Status::error(Status::Code::kIoError, "not listening");
    if (first_) {
      first_ = false;
      wait_for_subscriber();
      publish_map(to_ns(frame.stamp));
    }
    const std::uint64_t ns = to_ns(frame.stamp);
    publish_time(ns);
    const bool estimate = frame.status != TrackingStatus::kInitializing && frame.status != TrackingStatus::kNoScans;
    if (estimate) {
      const Isometry3& T = frame.T_world_imu;
      publish(kPose, ns, Json{{"timestamp", time_json(ns)}, {"frame_id", s_.map_frame}, {"pose", pose_json(T)}});
      Json tf = pose_json(T);
      publish(kTf, ns,
              Json{{"timestamp", time_json(ns)},
                   {"parent_frame_id", s_.map_frame},
                   {"child_frame_id", s_.base_frame},
                   {"translation", std::move(tf["position"])},
                   {"rotation", std::move(tf["orientation"])}});
      if (frame.cloud && subscribed(kScan)) publish(kScan, ns, scan_json(ns, frame));
      if (!frame.covariance.isZero(0.0)) publish(kCovariance, ns, covariance_json(ns, s_.map_frame, T, frame.covariance));
      add_to_path(T);
      last_stamp_ = frame.stamp;
      if (subscribed(kTrajectory) && (!path_published_ || frame.stamp - path_stamp_ >= s_.trajectory_period)) {
        publish_path(ns);
        path_stamp_ = frame.stamp;
      }
    }
    publish(kStatus, ns, status_json(ns, frame));
    return Status::ok();
  }

  Status finish() override {
    if (!server_) return Status::ok();
    if (first_) publish_map(0);
    if (!path_.empty()) publish_path(to_ns(last_stamp_));
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(s_.linger);
    while (std::chrono::steady_clock::now() < until && !(stop_ && stop_->load()))
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    server_->stop(5.0);  // the queues drain (5 s at most), then every client gets a close frame
    server_.reset();
    return Status::ok();
  }

 private:
  struct Latest {
    std::shared_ptr<const std::string> body;
    std::uint64_t ns = 0;
  };

  static std::string message_prefix(std::uint32_t subscription, std::uint64_t ns) {
    std::string p(13, '\0');
    p[0] = 0x01;  // messageData
    for (int k = 0; k < 4; ++k) p[1 + k] = static_cast<char>((subscription >> (8 * k)) & 0xff);
    for (int k = 0; k < 8; ++k) p[5 + k] = static_cast<char>((ns >> (8 * k)) & 0xff);
    return p;
  }

  /// The `time` capability: the app's clock is the data's (TF looked up at the messages' stamps).
  void publish_time(std::uint64_t ns) {
    std::string message(9, '\0');
    message[0] = 0x02;  // time
    for (int k = 0; k < 8; ++k) message[1 + k] = static_cast<char>((ns >> (8 * k)) & 0xff);
    std::vector<ClientId> to;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [client, subs] : subscriptions_) to.push_back(client);
    }
    for (const ClientId client : to) server_->send_binary(client, message, nullptr, false);
  }

  bool subscribed(int channel) const {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [client, subs] : subscriptions_)
      for (const auto& [id, ch] : subs)
        if (ch == channel) return true;
    return false;
  }

  void publish(int channel, std::uint64_t ns, const Json& message) {
    auto body = std::make_shared<const std::string>(message.dump());
    std::vector<std::pair<ClientId, std::uint32_t>> to;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      latest_[channel] = {body, ns};
      for (const auto& [client, subs] : subscriptions_)
        for (const auto& [id, ch] : subs)
          if (ch == channel) to.emplace_back(client, id);
    }
    for (const auto& [client, id] : to) server_->send_binary(client, message_prefix(id, ns), body, channels()[channel].droppable);
  }

  void publish_map(std::uint64_t ns) {
    if (!map_) return;
    publish(kMap, ns, point_cloud_json(ns, s_.map_frame, Isometry3::Identity(), *map_, nullptr));
    map_.reset();  // the message is what is kept now
  }

  void publish_path(std::uint64_t ns) {
    Json poses = Json::array();
    for (const Isometry3& T : path_) poses.push_back(pose_json(T));
    if (last_pose_valid_ && (path_.empty() || !last_pose_.isApprox(path_.back()))) poses.push_back(pose_json(last_pose_));
    publish(kTrajectory, ns, Json{{"timestamp", time_json(ns)}, {"frame_id", s_.map_frame}, {"poses", std::move(poses)}});
    path_published_ = true;
  }

  void add_to_path(const Isometry3& T) {
    last_pose_ = T;
    last_pose_valid_ = true;
    if (path_.empty() || (T.translation() - path_.back().translation()).norm() >= s_.trajectory_step) path_.push_back(T);
    if (path_.size() > 20000) {  // a long run: keep every other pose, the path's shape stays
      std::vector<Isometry3> half;
      for (std::size_t i = 0; i < path_.size(); i += 2) half.push_back(path_[i]);
      path_ = std::move(half);
    }
  }

  Json scan_json(std::uint64_t ns, const FrameOutput& frame) const {
    const PointCloud& cloud = *frame.cloud;
    const std::size_t cap = static_cast<std::size_t>(s_.scan_max_points);
    if (cloud.size() <= cap) return point_cloud_json(ns, s_.map_frame, frame.T_world_imu, cloud, nullptr);
    std::vector<std::size_t> idx(cap);
    for (std::size_t k = 0; k < cap; ++k) idx[k] = k * cloud.size() / cap;
    return point_cloud_json(ns, s_.map_frame, frame.T_world_imu, cloud, &idx);
  }

  static Json status_json(std::uint64_t ns, const FrameOutput& frame) {
    Json j{{"timestamp", time_json(ns)},
           {"index", frame.index},
           {"stamp", frame.stamp},
           {"status", to_string(frame.status)},
           {"num_points", frame.num_points},
           {"speed", frame.v_world.norm()},
           {"timings",
            {{"preprocess_ms", frame.timings.preprocess_ms},
             {"optimize_ms", frame.timings.optimize_ms},
             {"total_ms", frame.timings.total_ms}}}};
    if (frame.covariance.isZero(0.0)) {
      j["covariance"] = nullptr;
      j["position_sigma"] = nullptr;
      j["rotation_sigma_deg"] = nullptr;
    } else {
      Json c = Json::array();
      for (int r = 0; r < 6; ++r)
        for (int k = 0; k < 6; ++k) c.push_back(frame.covariance(r, k));
      j["covariance"] = std::move(c);
      const auto sigma = [&](int i) { return std::sqrt(std::max(0.0, frame.covariance(i, i))); };
      j["rotation_sigma_deg"] = {sigma(0) * 180.0 / M_PI, sigma(1) * 180.0 / M_PI, sigma(2) * 180.0 / M_PI};
      j["position_sigma"] = {sigma(3), sigma(4), sigma(5)};
    }
    return j;
  }

  /// An offline replay's first frame waits for a client's subscriptions: until one client has
  /// every channel, or 0.5 s passed since the last subscribe, or wait_for_client is over.
  void wait_for_subscriber() {
    if (s_.wait_for_client <= 0.0) return;
    spdlog::info("foxglove: waiting up to {} s for a client on ws://{}:{}", s_.wait_for_client, s_.host, server_->port());
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(s_.wait_for_client);
    std::unique_lock<std::mutex> lock(mutex_);
    while (std::chrono::steady_clock::now() < deadline && !(stop_ && stop_->load())) {
      bool all = false;
      for (const auto& [client, subs] : subscriptions_) {
        std::array<bool, kNumChannels> has{};
        for (const auto& [id, ch] : subs) has[ch] = true;
        all = all || std::all_of(has.begin(), has.end(), [](bool b) { return b; });
      }
      if (all) break;
      if (any_subscribe_ && std::chrono::steady_clock::now() - last_subscribe_ > std::chrono::milliseconds(500)) break;
      changed_.wait_for(lock, std::chrono::milliseconds(50));
    }
  }

  void on_open(ClientId client) {
    Json info{{"op", "serverInfo"},
              {"name", "tether"},
              {"capabilities", Json::array({"time"})},
              {"supportedEncodings", Json::array({"json"})},
              {"metadata", {{"map_frame", s_.map_frame}, {"base_frame", s_.base_frame}}},
              {"sessionId", std::to_string(session_id_)}};
    server_->send_text(client, info.dump());
    Json list = Json::array();
    for (int ch = 0; ch < kNumChannels; ++ch) {
      list.push_back({{"id", channel_id(ch)},
                      {"topic", channels()[ch].topic},
                      {"encoding", "json"},
                      {"schemaName", channels()[ch].schema_name},
                      {"schema", channels()[ch].schema},
                      {"schemaEncoding", "jsonschema"}});
    }
    server_->send_text(client, Json{{"op", "advertise"}, {"channels", std::move(list)}}.dump());
    std::lock_guard<std::mutex> lock(mutex_);
    subscriptions_[client];
  }

  void on_close(ClientId client) {
    std::lock_guard<std::mutex> lock(mutex_);
    subscriptions_.erase(client);
  }

  void send_status(ClientId client, int level, const std::string& message) {
    server_->send_text(client, Json{{"op", "status"}, {"level", level}, {"message", message}}.dump());
  }

  void on_text(ClientId client, const std::string& text) {
    Json j = Json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("op") || !j["op"].is_string()) {
      send_status(client, 2, "not a JSON object with an \"op\"");
      return;
    }
    const std::string op = j["op"];
    if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
      std::vector<std::pair<std::uint32_t, Latest>> replay;
      std::vector<std::string> problems;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        auto& subs = subscriptions_[client];
        for (const Json& s : j["subscriptions"]) {
          if (!s.is_object() || !s.contains("id") || !s.contains("channelId") || !s["id"].is_number_unsigned() ||
              !s["channelId"].is_number_unsigned()) {
            problems.push_back("a subscription needs an id and a channelId");
            continue;
          }
          const std::uint32_t id = s["id"], channel = s["channelId"];
          if (channel < 1 || channel > kNumChannels) {
            problems.push_back("no channel " + std::to_string(channel));
            continue;
          }
          if (subs.count(id)) {
            problems.push_back("subscription " + std::to_string(id) + " exists already");
            continue;
          }
          subs[id] = static_cast<int>(channel - 1);
          if (latest_[channel - 1].body) replay.emplace_back(id, latest_[channel - 1]);
        }
        any_subscribe_ = true;
        last_subscribe_ = std::chrono::steady_clock::now();
      }
      changed_.notify_all();
      for (const auto& [id, latest] : replay) server_->send_binary(client, message_prefix(id, latest.ns), latest.body, false);
      for (const std::string& p : problems) send_status(client, 1, p);
    } else if (op == "unsubscribe" && j.contains("subscriptionIds") && j["subscriptionIds"].is_array()) {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& subs = subscriptions_[client];
      for (const Json& id : j["subscriptionIds"])
        if (id.is_number_unsigned()) subs.erase(id.get<std::uint32_t>());
    } else {
      send_status(client, 1, "operation '" + op + "' is not supported by tether");
    }
  }

  FoxgloveSettings s_;
  const std::atomic<bool>* stop_ = nullptr;
  std::unique_ptr<foxglove::WebSocketServer> server_;
  PointCloudConstPtr map_;  ///< downsampled, until its message is made
  bool first_ = true;
  std::vector<Isometry3> path_;
  Isometry3 last_pose_ = Isometry3::Identity();
  bool last_pose_valid_ = false;
  bool path_published_ = false;
  double path_stamp_ = 0.0, last_stamp_ = 0.0;
  const std::uint64_t session_id_ = static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count());

  mutable std::mutex mutex_;  ///< guards what the server thread shares: subscriptions, latest messages
  std::condition_variable changed_;
  std::map<ClientId, std::map<std::uint32_t, int>> subscriptions_;  ///< client -> subscription id -> channel
  std::array<Latest, kNumChannels> latest_;
  bool any_subscribe_ = false;
  std::chrono::steady_clock::time_point last_subscribe_;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Sink, tether::FoxgloveSink, "foxglove", "0.1.0",
              "a Foxglove WebSocket server (ws://host:port): the map, scan, pose, trajectory, TF and status, live")
