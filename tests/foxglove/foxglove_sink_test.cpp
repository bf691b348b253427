// sink/foxglove seen by the Foxglove protocol's own client library (@foxglove/ws-protocol from
// npm, tests/foxglove/client.js, run with Node.js): `tether run` on a short simulated scenario
// with the foxglove sink (port 0, port_file, wait_for_client) and the trajectory sink; the client
// subscribes to every channel and decodes every message. What it got is checked against the run:
// the channels and their schemas, the map's downsampled point count, one pose per frame equal to
// trajectory.tum, the TF's frames, each scan's point count.
#include "common/run_command.hpp"

#include <tether/io.hpp>

#include <gtest/gtest.h>
#include <unistd.h>
#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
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

fs::path work_dir() { return fs::temp_directory_path() / ("tether_foxglove_test_" + std::to_string(::getpid())); }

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

// What the run and the client left.
std::string run_output_;
Json got_;
std::vector<TumPose> tum_;
fs::path map_path_;

std::string log(const std::string& name) {
  std::ifstream in(work_dir() / name);
  std::stringstream s;
  s << in.rdbuf();
  return "\n--- " + name + ":\n" + s.str();
}

/// `tether run` with the foxglove sink, and the Node client beside it.
void run_with_client() {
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
           "  - { module: trajectory, path: trajectory.tum }\n"
           "  - { module: foxglove, port: 0, port_file: foxglove.port, wait_for_client: 30, map_leaf: "
        << kMapLeaf << ", scan_max_points: " << kScanMaxPoints << " }\n";
  }
  const std::string out = (work_dir() / "run").string();
  const std::string node_dir = std::string(TETHER_SOURCE_DIR) + "/tests/foxglove";
  // The client waits for the port file, the run waits for the client; both bounded.
  const std::string command = "cd " + work_dir().string() + " && (timeout 120 " + TETHER_NODE + " " + node_dir + "/client.js " +
                              out + "/foxglove.port client.json 100 > client.log 2>&1 & " + "timeout 120 " + TETHER_BINARY_DIR +
                              "/bin/tether run " + pipeline.string() + " --out " + out +
                              " --no-progress > run.log 2>&1; echo run=$?; wait $!; echo client=$?)";
  run_output_ = testing::run_command(command).out;
  std::ifstream in(work_dir() / "client.json");
  if (in) got_ = Json::parse(in, nullptr, false);
  tum_ = read_tum(fs::path(out) / "trajectory.tum");
  map_path_ = fs::path(out) / "sim" / "map.pcd";
}

void EveryChannelIsAdvertisedWithFoxglovesSchemaNames() {
  EXPECT_EQ(got_["subprotocol"], "foxglove.websocket.v1");
  EXPECT_EQ(got_["serverInfo"]["name"], "tether");
  const std::map<std::string, std::string> expected = {
      {"/map", "foxglove.PointCloud"},          {"/scan", "foxglove.PointCloud"},   {"/pose", "foxglove.PoseInFrame"},
      {"/trajectory", "foxglove.PosesInFrame"}, {"/tf", "foxglove.FrameTransform"}, {"/status", "tether.Status"},
      {"/covariance", "foxglove.SceneUpdate"}};
  std::map<std::string, std::string> advertised;
  for (const Json& ch : got_["channels"]) {
    advertised[ch["topic"]] = ch["schemaName"];
    EXPECT_EQ(ch["encoding"], "json") << ch["topic"];
    EXPECT_EQ(ch["schemaEncoding"], "jsonschema") << ch["topic"];
    EXPECT_TRUE(ch["schemaParses"].get<bool>()) << ch["topic"];
  }
  EXPECT_EQ(advertised, expected);
  EXPECT_TRUE(got_["errors"].empty()) << got_["errors"].dump(1);
  EXPECT_TRUE(got_["logTimeMatches"].get<bool>());
  // The `time` capability: a time message per frame, the frame's stamp.
  ASSERT_EQ(got_["serverInfo"]["capabilities"], Json::array({"time"}));
  ASSERT_EQ(got_["times"].size(), got_["status"].size());
  for (std::size_t i = 0; i < tum_.size() && i < got_["times"].size(); ++i)
    EXPECT_NEAR(std::stod(got_["times"][i].get<std::string>()) * 1e-9, tum_[i].stamp, 1e-6) << i;
  EXPECT_TRUE(got_["closed"].get<bool>());
}

void MapArrivesOnceDownsampledToMapLeaf() {
  auto map = read_point_cloud(map_path_.string());
  ASSERT_TRUE(map) << map.status().message();
  std::set<std::tuple<long long, long long, long long>> voxels;
  for (const Eigen::Vector3f& p : map->points) {
    voxels.emplace(static_cast<long long>(std::floor(static_cast<double>(p.x()) / kMapLeaf)),
                   static_cast<long long>(std::floor(static_cast<double>(p.y()) / kMapLeaf)),
                   static_cast<long long>(std::floor(static_cast<double>(p.z()) / kMapLeaf)));
  }
  ASSERT_EQ(got_["map"].size(), 1u);
  const Json& m = got_["map"][0];
  EXPECT_EQ(m["points"].get<std::size_t>(), voxels.size());
  EXPECT_LT(voxels.size(), map->size());
  EXPECT_EQ(m["frame_id"], "map");
  EXPECT_EQ(m["stride"], 12);
  std::cout << "map: " << map->size() << " points -> " << m["points"] << " on /map (" << m["bytes"] << " bytes); sample point "
            << got_["samplePoint"] << "\n";
}

void OnePosePerFrameEqualToTheTrajectoryFile() {
  ASSERT_GT(tum_.size(), 10u);
  const Json& poses = got_["poses"];
  ASSERT_EQ(poses.size(), tum_.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < tum_.size(); ++i) {
    const Json& p = poses[i];
    EXPECT_EQ(p["frame_id"], "map");
    EXPECT_NEAR(std::stod(p["ns"].get<std::string>()) * 1e-9, tum_[i].stamp, 1e-6) << i;
    for (int k = 0; k < 3; ++k) {
      worst = std::max(worst, std::abs(p["position"][k].get<double>() - tum_[i].p[k]));
      EXPECT_NEAR(p["position"][k].get<double>(), tum_[i].p[k], 1e-6) << i;
    }
    double dot = 0.0;  // q and -q are one rotation
    for (int k = 0; k < 4; ++k) dot += p["orientation"][k].get<double>() * tum_[i].q[k];
    EXPECT_NEAR(std::abs(dot), 1.0, 1e-6) << i;
  }
  std::cout << poses.size() << " poses, worst position difference to trajectory.tum " << worst
            << " m; pose 0: " << poses[0].dump() << "\n";
  // The path: its last message ends at the last pose.
  ASSERT_FALSE(got_["trajectory"].empty());
  const Json& last = got_["trajectoryLast"]["position"];
  EXPECT_NEAR(last["x"].get<double>(), tum_.back().p[0], 1e-6);
  EXPECT_NEAR(last["y"].get<double>(), tum_.back().p[1], 1e-6);
  EXPECT_NEAR(last["z"].get<double>(), tum_.back().p[2], 1e-6);
  std::cout << got_["trajectory"].size() << " /trajectory messages, the last with " << got_["trajectory"].back() << " poses\n";
}

void TfIsMapToBaseLinkAtEveryPose() {
  ASSERT_EQ(got_["tf"].size(), tum_.size());
  for (std::size_t i = 0; i < tum_.size(); ++i) {
    const Json& t = got_["tf"][i];
    EXPECT_EQ(t["parent"], "map");
    EXPECT_EQ(t["child"], "base_link");
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(t["translation"][k].get<double>(), tum_[i].p[k], 1e-6);
  }
}

void EveryScanHasTheFramesPointCountUpToTheCap() {
  // /status has every frame; /scan those with a pose, in the same order.
  std::vector<std::size_t> expected;
  std::map<std::string, int> statuses;
  for (const Json& s : got_["status"]) {
    ++statuses[s["status"]];
    if (s["status"] != "initializing" && s["status"] != "no_scans")
      expected.push_back(std::min<std::size_t>(s["num_points"].get<std::size_t>(), kScanMaxPoints));
    // What a robot acts on, beside the status: on the map most points are map inliers; a recorded
    // run drops nothing; the latency covers at least the frame's own work.
    if (s["status"] == "tracking_on_map") {
      EXPECT_GT(s["inlier_share"].get<double>(), 0.5);
    }
    EXPECT_EQ(s["dropped_scans"].get<int>(), 0);
    EXPECT_GT(s["latency_ms"].get<double>(), 0.0);
  }
  const Json& scans = got_["scans"];
  ASSERT_EQ(scans.size(), expected.size());
  ASSERT_EQ(scans.size(), tum_.size());
  std::size_t capped = 0;
  for (std::size_t i = 0; i < scans.size(); ++i) {
    EXPECT_EQ(scans[i]["points"].get<std::size_t>(), expected[i]) << i;
    EXPECT_EQ(scans[i]["frame_id"], "map");
    EXPECT_NEAR(scans[i]["pose"]["position"]["x"].get<double>(), tum_[i].p[0], 1e-6);
    if (expected[i] == static_cast<std::size_t>(kScanMaxPoints)) ++capped;
  }
  std::cout << got_["status"].size() << " /status messages (";
  for (const auto& [s, n] : statuses) std::cout << s << " " << n << " ";
  std::cout << "), " << scans.size() << " /scan messages, " << capped << " of them capped at " << kScanMaxPoints
            << " points; message counts " << got_["counts"].dump() << "\n";
}

void CovarianceEllipsoidIsThreeSigmaAtThePose() {
  // Every frame with a pose has a covariance here; the ellipsoid's diameters are 6 sigma along the
  // principal axes: the eigenvalues of the status's translation block (a rotation keeps them).
  const Json& ellipsoids = got_["covariance"];
  ASSERT_EQ(ellipsoids.size(), tum_.size());
  std::size_t i = 0;
  for (const Json& s : got_["status"]) {
    if (s["covariance"].is_null()) continue;
    ASSERT_LT(i, ellipsoids.size());
    Eigen::Matrix3d sigma;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) sigma(r, c) = s["covariance"][(3 + r) * 6 + 3 + c].get<double>();
    Eigen::Vector3d expected = 6.0 * Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(sigma).eigenvalues().cwiseSqrt();
    Eigen::Vector3d got;
    for (int k = 0; k < 3; ++k) got[k] = ellipsoids[i]["size"][k].get<double>();
    std::sort(expected.data(), expected.data() + 3);
    std::sort(got.data(), got.data() + 3);
    EXPECT_LT((got - expected).norm(), 1e-9 + 1e-9 * expected.norm()) << i;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(ellipsoids[i]["position"][k].get<double>(), tum_[i].p[k], 1e-6) << i;
    EXPECT_EQ(ellipsoids[i]["frame_id"], "map");
    ++i;
  }
  EXPECT_EQ(i, ellipsoids.size());
  std::cout << ellipsoids.size() << " /covariance ellipsoids; the last's diameters " << ellipsoids.back()["size"] << " m\n";
}

// One run, one client: each check below is one part of what the client saw (a test each would
// run the pipeline once per test, as CTest runs every test in its own process).
TEST(FoxgloveSink, TheClientSeesTheWholeRun) {
  run_with_client();
  ASSERT_NE(run_output_.find("run=0"), std::string::npos) << run_output_ << log("run.log");
  ASSERT_NE(run_output_.find("client=0"), std::string::npos) << run_output_ << log("client.log");
  ASSERT_TRUE(got_.is_object()) << log("client.log");
  {
    SCOPED_TRACE("EveryChannelIsAdvertisedWithFoxglovesSchemaNames");
    EveryChannelIsAdvertisedWithFoxglovesSchemaNames();
  }
  {
    SCOPED_TRACE("MapArrivesOnceDownsampledToMapLeaf");
    MapArrivesOnceDownsampledToMapLeaf();
  }
  {
    SCOPED_TRACE("OnePosePerFrameEqualToTheTrajectoryFile");
    OnePosePerFrameEqualToTheTrajectoryFile();
  }
  {
    SCOPED_TRACE("TfIsMapToBaseLinkAtEveryPose");
    TfIsMapToBaseLinkAtEveryPose();
  }
  {
    SCOPED_TRACE("EveryScanHasTheFramesPointCountUpToTheCap");
    EveryScanHasTheFramesPointCountUpToTheCap();
  }
  {
    SCOPED_TRACE("CovarianceEllipsoidIsThreeSigmaAtThePose");
    CovarianceEllipsoidIsThreeSigmaAtThePose();
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(work_dir());
}

}  // namespace
}  // namespace tether
