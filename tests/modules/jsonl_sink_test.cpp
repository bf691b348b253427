// sink/jsonl: every frame as one line of JSON (checked by Python's json module too), to a file
// and as UDP datagrams on loopback; and a whole run's lines against its TUM trajectory, with
// covariances that are symmetric positive definite.
#include "common/run_command.hpp"
#include "module_fixture.hpp"

#include <tether/io.hpp>
#include <tether/sink.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <string>
#include <vector>

namespace tether {
namespace {

using test::make_configured;
using test::TempDir;

FrameOutput frame(int i) {
  FrameOutput f;
  f.index = static_cast<std::uint64_t>(i);
  f.stamp = 100.0 + 0.1 * i;
  f.T_world_imu.translation() = Vector3(i, 2.0 * i, -0.5 * i);
  f.T_world_imu.linear() = Eigen::AngleAxisd(0.01 * i, Vector3::UnitZ()).toRotationMatrix();
  f.covariance = Matrix6::Identity() * 1e-4 * (i + 1);
  f.covariance(0, 3) = f.covariance(3, 0) = 1e-5;
  f.v_world = Vector3(1.5, -0.25, 0.0);
  f.gyro_bias = Vector3(1e-3, 0, 0);
  f.status = i % 2 ? TrackingStatus::kTrackingOnMap : TrackingStatus::kDegraded;
  f.num_points = 1000 + i;
  f.timings.total_ms = 20.5;
  f.map_inlier_share = 0.875;
  f.latency_ms = 31.25 + i;
  f.dropped_scans = static_cast<std::uint64_t>(i / 3);
  return f;
}

void expect_is_frame(const nlohmann::json& j, int i) {
  const FrameOutput f = frame(i);
  EXPECT_EQ(j["index"], i);
  EXPECT_EQ(j["stamp"].get<double>(), f.stamp);  // shortest round trip: the very double
  EXPECT_EQ(j["status"], to_string(f.status));
  const Eigen::Quaterniond q(f.T_world_imu.linear());
  for (int k = 0; k < 3; ++k) EXPECT_EQ(j["position"][k].get<double>(), f.T_world_imu.translation()[k]);
  EXPECT_EQ(j["orientation"][2].get<double>(), q.z());
  EXPECT_EQ(j["orientation"][3].get<double>(), q.w());
  ASSERT_EQ(j["covariance"].size(), 36u);
  EXPECT_EQ(j["covariance"][3].get<double>(), f.covariance(0, 3));  // row-major
  EXPECT_EQ(j["covariance"][35].get<double>(), f.covariance(5, 5));
  EXPECT_EQ(j["velocity"][1].get<double>(), -0.25);
  EXPECT_EQ(j["gyro_bias"][0].get<double>(), 1e-3);
  EXPECT_EQ(j["points"], 1000 + i);
  EXPECT_EQ(j["frame_ms"].get<double>(), 20.5);
  EXPECT_EQ(j["inlier_share"].get<double>(), 0.875);
  EXPECT_EQ(j["latency_ms"].get<double>(), 31.25 + i);
  EXPECT_EQ(j["dropped_scans"], i / 3);
}

TEST(JsonlSink, OneObjectPerLineThatPythonReads) {
  TempDir dir;
  auto sink = make_configured<Sink>("jsonl", "path: frames.jsonl\n", dir.path());
  ASSERT_TRUE(sink) << sink.status().message();
  FrameOutput init = frame(0);
  init.status = TrackingStatus::kInitializing;
  ASSERT_TRUE((*sink)->write(init));  // no pose yet: left out
  for (int i = 1; i <= 10; ++i) ASSERT_TRUE((*sink)->write(frame(i)));
  FrameOutput unknown = frame(11);
  unknown.covariance.setZero();
  ASSERT_TRUE((*sink)->write(unknown));
  ASSERT_TRUE((*sink)->finish());
  std::ifstream in(dir.file("frames.jsonl"));
  std::vector<nlohmann::json> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(lines.size(), 11u);
  for (int i = 1; i <= 10; ++i) expect_is_frame(lines[static_cast<std::size_t>(i - 1)], i);
  EXPECT_TRUE(lines.back()["covariance"].is_null());
  const testing::CommandResult python = testing::run_command(
      "python3 -c \"import json,sys; f=[json.loads(l) for l in open(sys.argv[1])]; print(len(f), f[4]['position'][1], "
      "f[4]['status'])\" " +
      dir.file("frames.jsonl"));
  EXPECT_EQ(python.exit_code, 0) << python.out;
  EXPECT_EQ(python.out, "11 10.0 tracking_on_map\n");
}

TEST(JsonlSink, OneDatagramPerFrameOverUdp) {
  const int receiver = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(receiver, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(receiver, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
  socklen_t length = sizeof(address);
  ASSERT_EQ(::getsockname(receiver, reinterpret_cast<sockaddr*>(&address), &length), 0);
  const int port = ntohs(address.sin_port);
  auto sink = make_configured<Sink>("jsonl", "udp: 127.0.0.1:" + std::to_string(port) + "\n");
  ASSERT_TRUE(sink) << sink.status().message();
  for (int i = 1; i <= 5; ++i) ASSERT_TRUE((*sink)->write(frame(i)));
  ASSERT_TRUE((*sink)->finish());
  timeval timeout{2, 0};
  ::setsockopt(receiver, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  for (int i = 1; i <= 5; ++i) {
    char buffer[8192];
    const ssize_t n = ::recv(receiver, buffer, sizeof(buffer), 0);
    ASSERT_GT(n, 0) << "datagram " << i;
    expect_is_frame(nlohmann::json::parse(std::string(buffer, static_cast<std::size_t>(n))), i);
  }
  ::close(receiver);
}

TEST(JsonlSink, AnAddressThatIsNotHostAndPortIsAClearError) {
  auto no_port = make_configured<Sink>("jsonl", "udp: localhost\n");
  ASSERT_FALSE(no_port);
  EXPECT_NE(no_port.status().message().find("udp: 'localhost' is not host:port"), std::string::npos) << no_port.status().message();
  auto no_host = make_configured<Sink>("jsonl", "udp: no.such.host.invalid:9870\n");
  ASSERT_FALSE(no_host);
  EXPECT_NE(no_host.status().message().find("udp: no.such.host.invalid:9870: "), std::string::npos) << no_host.status().message();
}

// A whole run: the lines are the TUM trajectory's poses, and every covariance is symmetric and
// positive definite.
TEST(JsonlSink, ARunsLinesAreItsTrajectoryWithCovariances) {
  TempDir dir;
  const std::string config = dir.file("run.yaml");
  std::ofstream(config) << "source: { module: sim, scenario: indoor_easy }\n"
                           "preprocess:\n  - { module: deskew }\n  - { module: voxel_grid, leaf: 0.1 }\n"
                           "registration: { module: vgicp, resolution: 0.5 }\n"
                           "estimator: { mode: tight, window: 3.0 }\n"
                           "init: { from_reference: true }\n"
                           "sinks:\n  - { module: trajectory, path: trajectory.tum }\n  - { module: jsonl, path: frames.jsonl }\n";
  const testing::CommandResult run = testing::run_command(std::string(TETHER_BINARY_DIR) + "/bin/tether run " + config +
                                                          " --max-frames 40 --no-progress --out " + dir.path());
  ASSERT_EQ(run.exit_code, 0) << run.out;
  auto tum = read_tum(dir.file("trajectory.tum"));
  ASSERT_TRUE(tum) << tum.status().message();
  std::ifstream in(dir.file("frames.jsonl"));
  std::size_t k = 0;
  for (std::string line; std::getline(in, line); ++k) {
    const nlohmann::json j = nlohmann::json::parse(line);
    ASSERT_LT(k, tum->size());
    EXPECT_NEAR(j["stamp"].get<double>(), tum->at(k).stamp, 1e-9);
    const Vector3 p(j["position"][0], j["position"][1], j["position"][2]);
    EXPECT_NEAR((p - tum->at(k).T_world_imu.translation()).norm(), 0.0, 1e-5);
    ASSERT_EQ(j["covariance"].size(), 36u) << "frame " << k;
    Matrix6 C;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) C(r, c) = j["covariance"][6 * r + c];
    EXPECT_LT((C - C.transpose()).norm(), 1e-12 * C.norm());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6>(C).eigenvalues().minCoeff(), 0.0) << "frame " << k;
  }
  EXPECT_EQ(k, tum->size());
  EXPECT_GE(k, 30u);
}

}  // namespace
}  // namespace tether
