// sink/foxglove: a live view of tether in the Foxglove app. A Foxglove WebSocket protocol server
// (subprotocol foxglove.websocket.v1, the one foxglove_bridge speaks) on ws://host:port, with
// JSON messages in Foxglove's well-known schemas so that the app's 3D panel draws them: the map,
// the scan, the pose, the path, TF, the status and the covariance ellipsoid, the messages of
// modules/common/foxglove/messages.hpp (which sink/mcap records to a file). The map is sent once
// to every subscriber, and a new subscriber gets the latest message of its channel at once (the
// map, the path, the pose...). Every frame is preceded by a time message (capability `time`):
// the app's clock follows the data's stamps.
//
// Threading: write() runs on the pipeline thread and only enqueues (websocket_server.hpp): a slow
// client loses old scans and paths (droppable), never the map, poses, TF or status, and never
// blocks the pipeline. The server thread handles subscriptions.
#include "messages.hpp"  // modules/common/foxglove
#include "websocket_server.hpp"

#include <tether/log.hpp>
#include <tether/settings_table.hpp>
#include <tether/sink.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

namespace tether {
namespace {

using foxglove::Channel;
using foxglove::channels;
using foxglove::ClientId;
using foxglove::Json;
using foxglove::kNumChannels;
using foxglove::to_ns;

struct FoxgloveSettings {
  std::string host = "127.0.0.1";  ///< address to listen on; 0.0.0.0: every interface
  int port = 8765;                 ///< 0: any free port (logged, and written to port_file)
  std::string port_file;           ///< file to write the port to once listening ("": none)
  foxglove::MessageSettings messages;
  double wait_for_client = 0.0;  ///< [s] before the first frame, wait this long for a subscriber; 0: never
  double linger = 0.0;           ///< [s] keep serving this long after the run's end
  double queue_mb = 64.0;        ///< [MB] per-client queue before scans are dropped
};

constexpr std::uint32_t channel_id(int channel) { return static_cast<std::uint32_t>(channel) + 1; }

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
      foxglove::add_message_keys(t, &S::messages);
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
    publisher_ = std::make_unique<foxglove::Publisher>(
        s_.messages, [this](Channel channel, std::uint64_t ns, const Json& message) { publish(channel, ns, message); },
        [this](Channel channel) { return subscribed(channel); });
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
    const std::size_t n = publisher_->set_map(map);
    spdlog::info("foxglove: /map has {} points ({} in the map, {} m voxels)", n, map->size(), s_.messages.map_leaf);
    return Status::ok();
  }

  Status write(const FrameOutput& frame) override {
    if (!server_) return Status::error(Status::Code::kIoError, "not listening");
    const std::uint64_t ns = to_ns(frame.stamp);
    if (first_) {
      first_ = false;
      wait_for_subscriber();
      publisher_->publish_map(ns);
    }
    publish_time(ns);
    publisher_->write(frame);
    return Status::ok();
  }

  Status finish() override {
    if (!server_) return Status::ok();
    publisher_->finish();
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
              {"metadata", {{"map_frame", s_.messages.map_frame}, {"base_frame", s_.messages.base_frame}}},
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
  std::unique_ptr<foxglove::Publisher> publisher_;
  bool first_ = true;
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
