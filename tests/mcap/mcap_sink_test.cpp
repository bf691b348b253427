// sink/mcap read by Foxglove's own MCAP library (@mcap/core and @foxglove/wasm-zstd from npm,
// tests/rosbag2/node_modules; tests/mcap/read_mcap.js under Node.js): one `tether run` of 8 s of
// the simulated indoor_easy walk with the trajectory sink and three mcap sinks (zstd, lz4, none).
// Each file must open by its summary section and stream from its start with every CRC valid, and
// hold what the run did: every channel with Foxglove's schema names, /map once and first with the
// map's downsampled point count, one /pose, /tf and /scan per line of trajectory.tum (positions
// within 1e-6 m, log times = the frames' stamps), one /status per frame.
#include "common/run_command.hpp"

#include <tether/io.hpp>

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace tether {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr double kMapLeaf = 0.3;
constexpr int kScanMaxPoints = 1000;
const std::vector<std::string> kCompressions = {"zstd", "lz4", "none"};

fs::path work_dir() { return fs::temp_directory_path() / ("tether_mcap_test_" + std::to_string(::getpid())); }

struct TumPose {
  double stamp;
  double p[3];
  double q[4];
};

std::vector<TumPose> read_tum(const fs::path& path) {
  std::vector<TumPose> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    TumPose t{};
    s >> t.stamp >> t.p[0] >> t.p[1] >> t.p[2] >> t.q[0] >> t.q[1] >> t.q[2] >> t.q[3];
    if (s) out.push_back(t);
  }
  return out;
}

std::string file_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

double seconds(const Json& ns) { return std::stod(ns.get<std::string>()) * 1e-9; }

/// Voxels of edge `leaf` that the map's points occupy: /map's point count.
std::size_t occupied_voxels(const PointCloud& map, double leaf) {
  std::set<std::tuple<long long, long long, long long>> voxels;
  for (const Eigen::Vector3f& p : map.points) {
    voxels.emplace(static_cast<long long>(std::floor(static_cast<double>(p.x()) / leaf)),
                   static_cast<long long>(std::floor(static_cast<double>(p.y()) / leaf)),
                   static_cast<long long>(std::floor(static_cast<double>(p.z()) / leaf)));
  }
  return voxels.size();
}

class McapSink : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::string modules = std::string(TETHER_SOURCE_DIR) + "/tests/rosbag2/node_modules";
    if (std::string(TETHER_NODE).empty() || !fs::exists(modules + "/@mcap/core") ||
        !fs::exists(modules + "/@foxglove/wasm-zstd")) {
      skip_ = "needs node and `npm ci --prefix tests/rosbag2` (tools/setup.sh --deps)";
      return;
    }
    fs::create_directories(work_dir());
    const fs::path pipeline = work_dir() / "pipeline.yaml";
    {
      std::ofstream out(pipeline);
      out << "source: { module: sim, scenario: indoor_easy, duration: 8.0 }   # the walk starts after a few seconds\n"
             "preprocess:\n"
             "  - { module: crop, min_range: 0.3, max_range: 6.0 }\n"
             "  - { module: voxel_grid, leaf: 0.08 }\n"
             "registration: { module: vgicp, resolution: 0.25, k_neighbors: 10 }\n"
             "estimator: { mode: tight, window: 5.0, scan_to_scan: 3 }\n"
             "init: { from_reference: true }\n"
             "sinks:\n"
             "  - { module: trajectory, path: trajectory.tum }\n";
      for (const std::string& c : kCompressions)
        out << "  - { module: mcap, name: mcap_" << c << ", path: run_" << c << ".mcap, compression: " << c
            << ", map_leaf: " << kMapLeaf << ", scan_max_points: " << kScanMaxPoints << ", chunk_size: 262144 }\n";
    }
    out_ = work_dir() / "run";
    run_ = testing::run_command("timeout 120 " + std::string(TETHER_BINARY_DIR) + "/bin/tether run " + pipeline.string() +
                                " --out " + out_.string() + " --no-progress > " + (work_dir() / "run.log").string() +
                                " 2>&1; echo run=$?")
               .out;
    for (const std::string& c : kCompressions) {
      const fs::path json = work_dir() / ("read_" + c + ".json");
      const auto r =
          testing::run_command("NODE_PATH=" + modules + " timeout 60 " + TETHER_NODE + " " + TETHER_SOURCE_DIR +
                               "/tests/mcap/read_mcap.js " + (out_ / ("run_" + c + ".mcap")).string() + " > " + json.string());
      reader_exit_[c] = r.exit_code;
      reader_out_[c] = r.out;
      read_[c] = Json::parse(file_text(json), nullptr, false);
    }
  }

  void SetUp() override {
    if (!skip_.empty()) GTEST_SKIP() << skip_;
    ASSERT_NE(run_.find("run=0"), std::string::npos) << run_ << file_text(work_dir() / "run.log");
    tum_ = read_tum(out_ / "trajectory.tum");
    ASSERT_GT(tum_.size(), 10u);
  }

  static void TearDownTestSuite() {
    if (skip_.empty() && !failed_) fs::remove_all(work_dir());
  }
  void TearDown() override { failed_ = failed_ || HasFailure(); }

  /// What the reader found in the file of `compression`; fails the test when it could not read it.
  const Json& read(const std::string& compression) {
    const Json& j = read_[compression];
    EXPECT_EQ(reader_exit_[compression], 0) << reader_out_[compression];
    EXPECT_TRUE(j.is_object()) << reader_out_[compression];
    return j;
  }

  void EveryFileOpensByItsSummaryWithEveryCrcValid();
  void EveryChannelHasFoxglovesSchemaInJsonschema();
  void TheMapComesOnceAndFirstDownsampledToMapLeaf();
  void OnePosePerTrajectoryLineAtItsStamp();
  void MessageCountsAreTheRunsFrames();

  static inline std::string skip_, run_;
  static inline fs::path out_;
  static inline std::map<std::string, int> reader_exit_;
  static inline std::map<std::string, std::string> reader_out_;
  static inline std::map<std::string, Json> read_;
  static inline bool failed_ = false;
  std::vector<TumPose> tum_;
};

void McapSink::EveryFileOpensByItsSummaryWithEveryCrcValid() {
  for (const std::string& c : kCompressions) {
    SCOPED_TRACE(c);
    const Json& j = read(c);
    ASSERT_TRUE(j.is_object());
    EXPECT_TRUE(j["errors"].empty()) << j["errors"].dump(1);
    EXPECT_EQ(j["header"]["profile"], "");
    EXPECT_EQ(j["header"]["library"], "tether");
    EXPECT_NE(j["statistics"]["summaryCrc"].get<std::uint64_t>(), 0u);
    EXPECT_GE(j["statistics"]["chunks"].get<int>(), 2);  // 256 KiB chunks: the map's and the frames'
    EXPECT_EQ(j["statistics"]["compression"], Json::array({c == "none" ? "" : c}));
    // The stream reader (from the start, data-section CRC) and the indexed reader agree.
    EXPECT_TRUE(j["stream"]["done"].get<bool>());
    std::size_t total = 0;
    for (const auto& [topic, t] : j["topics"].items()) {
      total += t["count"].get<std::size_t>();
      EXPECT_EQ(j["statistics"]["channelCounts"][topic], t["count"]) << topic;
    }
    EXPECT_EQ(j["statistics"]["messages"].get<std::size_t>(), total);
    EXPECT_EQ(j["stream"]["messages"].get<std::size_t>(), total);
    std::cout << c << ": " << total << " messages in " << j["statistics"]["chunks"] << " chunks, "
              << fs::file_size(out_ / ("run_" + c + ".mcap")) << " bytes\n";
  }
}

void McapSink::EveryChannelHasFoxglovesSchemaInJsonschema() {
  const std::map<std::string, std::string> expected = {
      {"/map", "foxglove.PointCloud"},          {"/scan", "foxglove.PointCloud"},   {"/pose", "foxglove.PoseInFrame"},
      {"/trajectory", "foxglove.PosesInFrame"}, {"/tf", "foxglove.FrameTransform"}, {"/status", "tether.Status"},
      {"/covariance", "foxglove.SceneUpdate"}};
  for (const std::string& c : kCompressions) {
    SCOPED_TRACE(c);
    const Json& j = read(c);
    ASSERT_TRUE(j.is_object());
    std::map<std::string, std::string> got;
    for (const Json& ch : j["channels"]) {
      got[ch["topic"]] = ch["schemaName"];
      EXPECT_EQ(ch["messageEncoding"], "json") << ch["topic"];
      EXPECT_EQ(ch["schemaEncoding"], "jsonschema") << ch["topic"];
      EXPECT_TRUE(ch["schemaParses"].get<bool>()) << ch["topic"];
      EXPECT_GT(j["topics"][ch["topic"].get<std::string>()]["count"].get<int>(), 0) << ch["topic"];
    }
    EXPECT_EQ(got, expected);
  }
}

void McapSink::TheMapComesOnceAndFirstDownsampledToMapLeaf() {
  auto map = read_point_cloud((out_ / "sim" / "map.pcd").string());
  ASSERT_TRUE(map) << map.status().message();
  const std::size_t voxels = occupied_voxels(*map, kMapLeaf);
  for (const std::string& c : kCompressions) {
    SCOPED_TRACE(c);
    const Json& j = read(c);
    ASSERT_TRUE(j.is_object());
    ASSERT_EQ(j["map"].size(), 1u);
    const Json& m = j["map"][0];
    EXPECT_EQ(m["points"].get<std::size_t>(), voxels);
    EXPECT_EQ(m["frame_id"], "map");
    EXPECT_EQ(m["stride"], 12);
    EXPECT_EQ(j["topics"]["/map"]["first"], j["topics"]["/status"]["first"]);  // the first frame's stamp
    if (c == "zstd")
      std::cout << "/map: " << voxels << " points (" << map->size() << " in the map, " << kMapLeaf << " m voxels)\n";
  }
}

void McapSink::OnePosePerTrajectoryLineAtItsStamp() {
  for (const std::string& c : kCompressions) {
    SCOPED_TRACE(c);
    const Json& j = read(c);
    ASSERT_TRUE(j.is_object());
    const Json& poses = j["poses"];
    ASSERT_EQ(poses.size(), tum_.size());
    ASSERT_EQ(j["tf"].size(), tum_.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < tum_.size(); ++i) {
      const Json& p = poses[i];
      EXPECT_EQ(p["frame_id"], "map");
      EXPECT_NEAR(seconds(p["log"]), tum_[i].stamp, 1e-6) << i;
      double dot = 0.0;  // q and -q are one rotation
      for (int k = 0; k < 4; ++k) dot += p["orientation"][k].get<double>() * tum_[i].q[k];
      EXPECT_NEAR(std::abs(dot), 1.0, 1e-6) << i;
      for (int k = 0; k < 3; ++k) {
        worst = std::max(worst, std::abs(p["position"][k].get<double>() - tum_[i].p[k]));
        EXPECT_NEAR(p["position"][k].get<double>(), tum_[i].p[k], 1e-6) << i;
        EXPECT_NEAR(j["tf"][i]["translation"][k].get<double>(), tum_[i].p[k], 1e-6) << i;
      }
      EXPECT_EQ(j["tf"][i]["parent"], "map");
      EXPECT_EQ(j["tf"][i]["child"], "base_link");
    }
    // The path's last message ends at the last pose.
    ASSERT_FALSE(j["trajectory"].empty());
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(j["trajectory"].back()["last"][k].get<double>(), tum_.back().p[k], 1e-6);
    std::cout << c << ": " << poses.size() << " poses = trajectory.tum lines, worst position difference " << worst << " m; "
              << j["trajectory"].size() << " /trajectory messages, the last with " << j["trajectory"].back()["poses"]
              << " poses\n";
  }
}

void McapSink::MessageCountsAreTheRunsFrames() {
  const Json summary = Json::parse(file_text(out_ / "summary.json"), nullptr, false);
  ASSERT_TRUE(summary.is_object());
  const std::size_t frames = summary["frames"].get<std::size_t>();
  for (const std::string& c : kCompressions) {
    SCOPED_TRACE(c);
    const Json& j = read(c);
    ASSERT_TRUE(j.is_object());
    const Json& topics = j["topics"];
    EXPECT_EQ(topics["/status"]["count"].get<std::size_t>(), frames);
    std::size_t with_pose = 0, with_covariance = 0;
    std::vector<std::size_t> scan_points;
    for (const Json& s : j["status"]) {
      if (s["status"] == "initializing" || s["status"] == "no_scans") continue;
      ++with_pose;
      if (s["has_covariance"].get<bool>()) ++with_covariance;
      scan_points.push_back(std::min<std::size_t>(s["num_points"].get<std::size_t>(), kScanMaxPoints));
    }
    EXPECT_EQ(with_pose, tum_.size());
    EXPECT_EQ(topics["/pose"]["count"].get<std::size_t>(), tum_.size());
    EXPECT_EQ(topics["/tf"]["count"].get<std::size_t>(), tum_.size());
    EXPECT_EQ(topics["/scan"]["count"].get<std::size_t>(), tum_.size());
    EXPECT_EQ(topics["/covariance"]["count"].get<std::size_t>(), with_covariance);
    ASSERT_EQ(j["scans"].size(), scan_points.size());
    for (std::size_t i = 0; i < scan_points.size(); ++i) {
      EXPECT_EQ(j["scans"][i]["points"].get<std::size_t>(), scan_points[i]) << i;
      EXPECT_NEAR(j["scans"][i]["position"][0].get<double>(), tum_[i].p[0], 1e-6) << i;
    }
    if (c == "zstd") {
      std::cout << frames << " frames; messages per topic:";
      for (const auto& [topic, t] : topics.items()) std::cout << " " << topic << " " << t["count"];
      std::cout << "; log times " << topics["/status"]["first"].get<std::string>() << " .. "
                << topics["/status"]["last"].get<std::string>() << " ns\n";
    }
  }
  // The three files hold the same messages.
  EXPECT_EQ(read("zstd")["topics"], read("lz4")["topics"]);
  EXPECT_EQ(read("zstd")["topics"], read("none")["topics"]);
  EXPECT_EQ(read("zstd")["poses"], read("none")["poses"]);
}

// One run, three files: each check above is one part of what the reader found (a test each would
// run the pipeline once per test, as CTest runs every test in its own process).
TEST_F(McapSink, TheReaderFindsTheWholeRunInEveryFile) {
  {
    SCOPED_TRACE("EveryFileOpensByItsSummaryWithEveryCrcValid");
    EveryFileOpensByItsSummaryWithEveryCrcValid();
  }
  {
    SCOPED_TRACE("EveryChannelHasFoxglovesSchemaInJsonschema");
    EveryChannelHasFoxglovesSchemaInJsonschema();
  }
  {
    SCOPED_TRACE("TheMapComesOnceAndFirstDownsampledToMapLeaf");
    TheMapComesOnceAndFirstDownsampledToMapLeaf();
  }
  {
    SCOPED_TRACE("OnePosePerTrajectoryLineAtItsStamp");
    OnePosePerTrajectoryLineAtItsStamp();
  }
  {
    SCOPED_TRACE("MessageCountsAreTheRunsFrames");
    MessageCountsAreTheRunsFrames();
  }
}

}  // namespace
}  // namespace tether
