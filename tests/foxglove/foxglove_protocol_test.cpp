// sink/foxglove in process, seen byte by byte by the raw-socket client: serverInfo and advertise on
// connect, subscribe/unsubscribe, messageData's header (opcode, subscription id, log time), the map
// downsampled once per subscriber, the pose's numbers, and parameter errors that name their key.
#include "modules/module_fixture.hpp"
#include "raw_client.hpp"

#include <tether/sink.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <fstream>
#include <map>
#include <string>

namespace tether::foxglove {
namespace {

using Json = nlohmann::json;
using test::make_configured;
using test::TempDir;

struct Message {
  std::uint32_t subscription = 0;
  std::uint64_t log_ns = 0;
  Json body;
};

/// The next server message as messageData (binary, opcode 0x01), or nothing within the timeout.
/// Time messages (binary, opcode 0x02, before every frame) are checked and skipped.
std::optional<Message> read_message(RawClient& c, double timeout_s = 5.0) {
  auto f = c.read_frame(timeout_s);
  while (f && f->opcode == 0x2 && !f->payload.empty() && f->payload[0] == 0x02) {
    EXPECT_EQ(f->payload.size(), 9u);
    f = c.read_frame(timeout_s);
  }
  if (!f || f->opcode != 0x2 || f->payload.size() < 13 || f->payload[0] != 0x01) return std::nullopt;
  Message m;
  for (int k = 0; k < 4; ++k) m.subscription |= std::uint32_t{static_cast<unsigned char>(f->payload[1 + k])} << (8 * k);
  for (int k = 0; k < 8; ++k) m.log_ns |= std::uint64_t{static_cast<unsigned char>(f->payload[5 + k])} << (8 * k);
  m.body = Json::parse(f->payload.substr(13), nullptr, false);
  return m;
}

class FoxgloveProtocol : public ::testing::Test {
 protected:
  void SetUp() override {
    auto sink = make_configured<Sink>("foxglove", "port: 0\nport_file: port.txt\nmap_leaf: 1.0\nbase_frame: imu\n", dir_.path());
    ASSERT_TRUE(sink) << sink.status().message();
    sink_ = *sink;
    std::ifstream in(dir_.file("port.txt"));
    in >> port_;
    ASSERT_GT(port_, 0);
    client_ = std::make_unique<RawClient>(port_);
    ASSERT_TRUE(client_->handshake());
    auto info = client_->read_frame();
    ASSERT_TRUE(info);
    ASSERT_EQ(info->opcode, 0x1);
    const Json j = Json::parse(info->payload);
    EXPECT_EQ(j["op"], "serverInfo");
    EXPECT_EQ(j["name"], "tether");
    EXPECT_EQ(j["capabilities"], Json::array({"time"}));
    auto advertise = client_->read_frame();
    ASSERT_TRUE(advertise);
    const Json a = Json::parse(advertise->payload);
    ASSERT_EQ(a["op"], "advertise");
    for (const Json& ch : a["channels"]) channel_[ch["topic"]] = ch["id"];
    ASSERT_EQ(channel_.size(), 7u);
  }

  void subscribe(std::uint32_t id, const std::string& topic) {
    client_->send_raw(RawClient::frame(
        0x1, Json{{"op", "subscribe"}, {"subscriptions", {{{"id", id}, {"channelId", channel_.at(topic)}}}}}.dump()));
  }

  /// Returns once the server thread has handled everything sent before: it answers messages in order.
  static void sync(RawClient& c) {
    c.send_raw(RawClient::frame(0x1, R"({"op":"sync"})"));
    auto f = c.read_frame();
    ASSERT_TRUE(f);
    ASSERT_EQ(Json::parse(f->payload)["op"], "status");
  }

  static FrameOutput frame(std::uint64_t index, double stamp, const Vector3& position) {
    FrameOutput f;
    f.index = index;
    f.stamp = stamp;
    f.status = TrackingStatus::kTrackingOnMap;
    f.T_world_imu.translation() = position;
    f.T_world_imu.linear() = Eigen::AngleAxisd(0.5, Vector3::UnitZ()).toRotationMatrix();
    auto cloud = std::make_shared<PointCloud>();
    for (int i = 0; i < 7; ++i) cloud->points.emplace_back(static_cast<float>(i), 0.5f, -0.25f);
    f.cloud = cloud;
    f.num_points = cloud->size();
    return f;
  }

  TempDir dir_;
  std::shared_ptr<Sink> sink_;
  int port_ = 0;
  std::unique_ptr<RawClient> client_;
  std::map<std::string, std::uint32_t> channel_;
};

TEST_F(FoxgloveProtocol, SubscribedPoseMapAndTfArriveAsMessageData) {
  // A 1 m voxel map: 4 points in 2 voxels.
  auto map = std::make_shared<PointCloud>();
  map->points = {{0.1f, 0.1f, 0.1f}, {0.9f, 0.9f, 0.9f}, {5.2f, 0.3f, 0.3f}, {5.4f, 0.5f, 0.1f}};
  ASSERT_TRUE(sink_->wants_map());
  ASSERT_TRUE(sink_->set_map(map));
  subscribe(7, "/pose");
  subscribe(9, "/map");
  subscribe(11, "/tf");
  sync(*client_);
  ASSERT_TRUE(sink_->write(frame(3, 12.25, {1.0, -2.0, 0.5})));
  std::map<std::uint32_t, Message> got;
  for (int k = 0; k < 3; ++k) {
    auto m = read_message(*client_);
    ASSERT_TRUE(m) << k;
    got[m->subscription] = *m;
  }
  ASSERT_EQ(got.count(9), 1u);
  const Json& m = got[9].body;
  EXPECT_EQ(m["frame_id"], "map");
  EXPECT_EQ(m["point_stride"], 12);
  EXPECT_EQ(m["data"].get<std::string>().size(), 4u * ((2 * 12 + 2) / 3));  // two points, base64
  ASSERT_EQ(got.count(7), 1u);
  EXPECT_EQ(got[7].log_ns, 12250000000ull);
  const Json& p = got[7].body;
  EXPECT_EQ(p["timestamp"]["sec"], 12);
  EXPECT_EQ(p["timestamp"]["nsec"], 250000000);
  EXPECT_DOUBLE_EQ(p["pose"]["position"]["x"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(p["pose"]["position"]["y"].get<double>(), -2.0);
  EXPECT_NEAR(p["pose"]["orientation"]["z"].get<double>(), std::sin(0.25), 1e-12);
  EXPECT_NEAR(p["pose"]["orientation"]["w"].get<double>(), std::cos(0.25), 1e-12);
  ASSERT_EQ(got.count(11), 1u);
  EXPECT_EQ(got[11].body["parent_frame_id"], "map");
  EXPECT_EQ(got[11].body["child_frame_id"], "imu");

  // Unsubscribed: no more poses; a scan subscription gets the next frame's scan, and a second
  // client subscribing to /map gets the map at once.
  client_->send_raw(RawClient::frame(0x1, R"({"op":"unsubscribe","subscriptionIds":[7,11]})"));
  subscribe(12, "/scan");
  RawClient second(port_);
  ASSERT_TRUE(second.handshake());
  ASSERT_TRUE(second.read_frame());  // serverInfo
  ASSERT_TRUE(second.read_frame());  // advertise
  second.send_raw(RawClient::frame(
      0x1, Json{{"op", "subscribe"}, {"subscriptions", {{{"id", 0}, {"channelId", channel_.at("/map")}}}}}.dump()));
  auto again = read_message(second);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->body["data"], m["data"]);
  sync(*client_);
  ASSERT_TRUE(sink_->write(frame(4, 12.35, {1.1, -2.0, 0.5})));
  auto scan = read_message(*client_);
  ASSERT_TRUE(scan);
  EXPECT_EQ(scan->subscription, 12u);
  EXPECT_EQ(scan->body["data"].get<std::string>().size(), 4u * ((7 * 12 + 2) / 3));
  EXPECT_DOUBLE_EQ(scan->body["pose"]["position"]["x"].get<double>(), 1.1);
  EXPECT_FALSE(read_message(*client_, 0.3));  // nothing else: the pose and TF were unsubscribed
  ASSERT_TRUE(sink_->finish());
}

TEST_F(FoxgloveProtocol, UnknownOperationsAndChannelsGetAStatusMessage) {
  client_->send_raw(RawClient::frame(0x1, R"({"op":"advertise","channels":[]})"));
  auto f = client_->read_frame();
  ASSERT_TRUE(f);
  Json j = Json::parse(f->payload);
  EXPECT_EQ(j["op"], "status");
  EXPECT_NE(j["message"].get<std::string>().find("advertise"), std::string::npos);
  client_->send_raw(RawClient::frame(0x1, R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]})"));
  f = client_->read_frame();
  ASSERT_TRUE(f);
  j = Json::parse(f->payload);
  EXPECT_EQ(j["op"], "status");
  EXPECT_NE(j["message"].get<std::string>().find("99"), std::string::npos);
  client_->send_raw(RawClient::frame(0x1, "not json"));
  f = client_->read_frame();
  ASSERT_TRUE(f);
  EXPECT_EQ(Json::parse(f->payload)["op"], "status");
}

TEST(FoxgloveSinkConfig, ErrorsNameTheKey) {
  auto bad = make_configured<Sink>("foxglove", "port: 70000\n");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.status().message().find("port"), std::string::npos) << bad.status().message();
  TempDir dir;
  auto first = make_configured<Sink>("foxglove", "port: 0\nport_file: p.txt\n", dir.path());
  ASSERT_TRUE(first) << first.status().message();
  int port = 0;
  std::ifstream(dir.file("p.txt")) >> port;
  ASSERT_GT(port, 0);
  auto second = make_configured<Sink>("foxglove", "port: " + std::to_string(port) + "\n");
  ASSERT_FALSE(second);
  EXPECT_NE(second.status().message().find("127.0.0.1:" + std::to_string(port)), std::string::npos) << second.status().message();
}

}  // namespace
}  // namespace tether::foxglove
