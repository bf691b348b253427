// sink/ros2 (Cyclone DDS) against an independent DDS implementation: tests/ros2/ros2_peer, on
// eProsima Fast DDS with types fastddsgen made from the same ROS 2 IDL, subscribes over loopback
// (a private domain, Cyclone on 127.0.0.1 only, Fast DDS with UDPv4 on 127.0.0.1 only) while
// `tether run` localizes a short simulated scenario with the ros2 sink.
//  - Every frame's Odometry, PoseWithCovarianceStamped and TF arrive, with the stamps and poses of
//    the run's trajectory.tum (1e-6 m) and frames.jsonl (the same doubles), the frame ids set;
//  - the covariance is the window's, rotated into the map's axes and reordered to ROS's
//    [x y z rot_x rot_y rot_z]; the twist is the velocity in the base frame;
//  - the diagnostics carry every frame's status, OK while tracking on the map;
//  - with odom_frame set, and the peer's robot odometry on /tf, TF is map -> odom composed with it;
//  - a ROS_DOMAIN_ID that is no number and a topic that is no ROS 2 name are refused, naming them;
//  - source/ros2: the peer publishes a simulated recording (PointCloud2, Imu, /tf_static) and
//    `tether run` on it localizes as the offline run on the same recording does.
#include "common/run_command.hpp"

#include <tether/io.hpp>
#include <tether/lie.hpp>
#include <tether/point_fields.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace tether {
namespace {

namespace fs = std::filesystem;

const std::string kTether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
const std::string kPeer = std::string(TETHER_BINARY_DIR) + "/bin/ros2_peer";

/// Where the operator test's peer hears tether's frames (sink/jsonl over UDP).
int udp_port() { return 40000 + static_cast<int>(::getpid() % 20000); }

fs::path work_dir() { return fs::temp_directory_path() / ("tether_ros2_test_" + std::to_string(::getpid())); }

/// A child process running `command` through the shell, in its own process group.
struct Child {
  pid_t pid = -1;
  explicit Child(const std::string& command) {
    pid = ::fork();
    if (pid == 0) {
      ::setpgid(0, 0);
      ::execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  /// The exit status, or -1 when it did not end within `seconds` (then it is killed).
  int wait(double seconds) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      int status = 0;
      if (::waitpid(pid, &status, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ::kill(-pid, SIGKILL);
    return -1;
  }
  ~Child() {
    if (pid > 0) {
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
};

struct Received {
  std::string kind;
  double stamp = 0.0;
  std::vector<std::string> words;  ///< what follows the stamp
  double number(std::size_t i) const { return std::stod(words.at(i)); }
};

std::vector<Received> read_received(const fs::path& path) {
  std::vector<Received> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    std::istringstream fields(line);
    Received r;
    long sec = 0;
    unsigned long nanosec = 0;
    if (!(fields >> r.kind >> sec >> nanosec)) continue;
    r.stamp = static_cast<double>(sec) + 1e-9 * static_cast<double>(nanosec);
    for (std::string w; fields >> w;) r.words.push_back(w);
    out.push_back(r);
  }
  return out;
}

std::vector<Received> of_kind(const std::vector<Received>& all, const std::string& kind) {
  std::vector<Received> out;
  for (const Received& r : all)
    if (r.kind == kind) out.push_back(r);
  return out;
}

std::vector<nlohmann::json> read_lines(const fs::path& path) {
  std::vector<nlohmann::json> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

Vector3 vec3(const nlohmann::json& j) { return Vector3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); }

Eigen::Quaterniond quat(const nlohmann::json& j) {
  return Eigen::Quaterniond(j[3].get<double>(), j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
}

/// What sink/ros2 should publish for the jsonl line's covariance (base = IMU): rotated into the
/// map's axes, then [rot; trans] -> [trans; rot].
Matrix6 expected_ros_covariance(const nlohmann::json& line) {
  Matrix6 C;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) C(r, c) = line["covariance"][6 * r + c].get<double>();
  const Eigen::Matrix3d R = quat(line["orientation"]).normalized().toRotationMatrix();
  Matrix6 J = Matrix6::Zero();
  J.topLeftCorner<3, 3>() = R;
  J.bottomRightCorner<3, 3>() = R;
  const Matrix6 M = J * C * J.transpose();
  Matrix6 P = Matrix6::Zero();  // [trans; rot] = P [rot; trans]
  P.topRightCorner<3, 3>().setIdentity();
  P.bottomLeftCorner<3, 3>().setIdentity();
  return P * M * P.transpose();
}

class Ros2Dds : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::create_directories(work_dir());
    // A private domain (RTPS ports 7400 + 250 d: d <= 232), loopback only, unicast discovery.
    domain_ = 20 + static_cast<int>(::getpid() % 200);
    const fs::path cyclone = work_dir() / "cyclonedds.xml";
    std::ofstream(cyclone) << "<CycloneDDS><Domain id=\"any\"><General><Interfaces>"
                              "<NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
                              "<AllowMulticast>false</AllowMulticast></General>"
                              "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
                              "<MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
                              "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>\n";
    ::setenv("CYCLONEDDS_URI", ("file://" + cyclone.string()).c_str(), 1);
    ::setenv("ROS_DOMAIN_ID", std::to_string(domain_).c_str(), 1);
  }
  static void TearDownTestSuite() {
    if (std::getenv("TETHER_KEEP_TEST_DIR") == nullptr) fs::remove_all(work_dir());  // kept: to look at
  }

  /// A short indoor_easy run (sim) into `out` with the trajectory, jsonl and ros2 sinks
  /// (`ros2` holds the latter's extra settings).
  static fs::path write_pipeline(const std::string& name, const std::string& ros2) {
    const fs::path path = work_dir() / (name + ".yaml");
    std::ofstream(path) << "source: { module: sim, scenario: indoor_easy, duration: 4 }\n"
                           "preprocess:\n  - { module: crop, min_range: 0.3, max_range: 6.0 }\n"
                           "  - { module: voxel_grid, leaf: 0.08 }\n"
                           "registration: { module: vgicp, resolution: 0.25 }\n"
                           "estimator: { mode: tight, window: 3.0 }\n"
                           "init: { from_reference: true }\n"
                           "sinks:\n  - { module: trajectory, path: trajectory.tum }\n"
                           "  - { module: jsonl, path: frames.jsonl }\n"
                           "  - { module: ros2, wait_for_subscribers: 1, wait_timeout: 60, durability: transient_local,"
                           " depth: 10000"
                        << ros2 << " }\n";
    return path;
  }

  static int domain_;
};

int Ros2Dds::domain_ = 0;

TEST_F(Ros2Dds, EveryFrameArrivesAsOdometryPoseTfAndDiagnostics) {
  const fs::path out = work_dir() / "run";
  const fs::path pipeline = write_pipeline("plain", "");
  Child peer("exec " + kPeer + " --domain " + std::to_string(domain_) + " --out " + (work_dir() / "received.txt").string() +
             " --transient-local --timeout 240 > " + (work_dir() / "peer.log").string() + " 2>&1");
  const testing::CommandResult run =
      testing::run_command(kTether + " run " + pipeline.string() + " --no-progress --out " + out.string());
  ASSERT_EQ(run.exit_code, 0) << run.out;
  ASSERT_EQ(peer.wait(30.0), 0) << "the peer did not see tether come and go";

  const auto tum = read_tum((out / "trajectory.tum").string());
  ASSERT_TRUE(tum.is_ok()) << tum.status().message();
  const std::vector<nlohmann::json> frames = read_lines(out / "frames.jsonl");
  ASSERT_GT(tum.value().size(), 30u);
  ASSERT_EQ(frames.size(), tum.value().size());
  const std::vector<Received> received = read_received(work_dir() / "received.txt");
  const std::vector<Received> odom = of_kind(received, "odom"), pose = of_kind(received, "pose"), tf = of_kind(received, "tf"),
                              diag = of_kind(received, "diag");
  ASSERT_EQ(odom.size(), tum.value().size());
  ASSERT_EQ(pose.size(), tum.value().size());
  ASSERT_EQ(tf.size(), tum.value().size());
  ASSERT_GE(diag.size(), tum.value().size());

  double worst_position = 0.0, worst_covariance = 0.0;
  for (std::size_t i = 0; i < odom.size(); ++i) {
    const ReferencePose& ref = tum.value()[i];
    const nlohmann::json& line = frames[i];
    const Vector3 p = vec3(line["position"]);
    const Eigen::Quaterniond q = quat(line["orientation"]);
    // Odometry: map -> base_link, the pose, the covariance, the twist in the base frame.
    const Received& o = odom[i];
    EXPECT_NEAR(o.stamp, line["stamp"].get<double>(), 2e-9);
    EXPECT_NEAR(o.stamp, ref.stamp, 1e-6);
    EXPECT_EQ(o.words[0], "map");
    EXPECT_EQ(o.words[1], "base_link");
    const Vector3 po(o.number(2), o.number(3), o.number(4));
    const Eigen::Quaterniond qo(o.number(8), o.number(5), o.number(6), o.number(7));
    worst_position = std::max(worst_position, (po - ref.T_world_imu.translation()).norm());
    EXPECT_LT((po - ref.T_world_imu.translation()).norm(), 1e-6) << "frame " << i;
    EXPECT_LT((po - p).norm(), 1e-12);
    EXPECT_GT(std::abs(qo.dot(q)), 1.0 - 1e-12) << "frame " << i;
    EXPECT_LT(Eigen::AngleAxisd(Eigen::Quaterniond(ref.T_world_imu.linear()).inverse() * qo).angle(), 1e-6);
    const Matrix6 expected = expected_ros_covariance(line);
    Matrix6 got;
    for (int k = 0; k < 36; ++k) got(k / 6, k % 6) = o.number(9 + static_cast<std::size_t>(k));
    const double scale = expected.cwiseAbs().maxCoeff();
    ASSERT_GT(scale, 0.0);
    worst_covariance = std::max(worst_covariance, (got - expected).cwiseAbs().maxCoeff() / scale);
    EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-9 * scale) << "frame " << i << "\n" << got << "\n" << expected;
    const Vector3 v = q.normalized().toRotationMatrix().transpose() * vec3(line["velocity"]);
    EXPECT_LT((Vector3(o.number(45), o.number(46), o.number(47)) - v).norm(), 1e-9);
    // The pose message: the same pose and covariance, frame_id map.
    const Received& s = pose[i];
    EXPECT_NEAR(s.stamp, o.stamp, 1e-12);
    EXPECT_EQ(s.words[0], "map");
    for (std::size_t k = 1; k < 44; ++k) EXPECT_EQ(s.words[k], o.words[k + 1]) << "frame " << i << " number " << k;
    // TF: map -> base_link, the same pose.
    const Received& t = tf[i];
    EXPECT_NEAR(t.stamp, o.stamp, 1e-12);
    EXPECT_EQ(t.words[0], "map");
    EXPECT_EQ(t.words[1], "base_link");
    for (std::size_t k = 2; k < 9; ++k) EXPECT_EQ(t.words[k], o.words[k]) << "frame " << i;
  }
  // The diagnostics: one per frame (initializing ones too), the statuses the run reported.
  std::map<double, std::string> status_at;
  for (const nlohmann::json& line : frames) status_at[line["stamp"].get<double>()] = line["status"].get<std::string>();
  std::size_t matched = 0;
  for (const Received& d : diag) {
    EXPECT_EQ(d.words.at(2), "tether");  // hardware_id: node_name
    EXPECT_EQ(d.words.back(), "localization");
    const int level = std::stoi(d.words.at(0));
    const std::string status = d.words.at(1);
    EXPECT_EQ(d.words.at(3), "status=" + status);
    EXPECT_EQ(level, status == "tracking_on_map" ? 0 : (status == "lost" || status == "no_scans" ? 2 : 1)) << status;
    const auto at = status_at.lower_bound(d.stamp - 1e-6);
    if (at != status_at.end() && std::abs(at->first - d.stamp) < 1e-6) {
      EXPECT_EQ(at->second, status);
      ++matched;
    }
  }
  EXPECT_EQ(matched, frames.size());
  // The node on the ROS 2 graph (ros2 node list): /tether with the sink's 4 writers, their GIDs the
  // participant's.
  const std::vector<Received> nodes = of_kind(received, "node");
  ASSERT_FALSE(nodes.empty()) << "nothing on ros_discovery_info";
  EXPECT_EQ(nodes.back().words, (std::vector<std::string>{"/", "tether", "0", "4", "1"}));
  std::printf("%zu frames: worst position %.3g m, worst covariance %.3g (relative)\n", odom.size(), worst_position,
              worst_covariance);
}

TEST_F(Ros2Dds, WithAnOdomFrameTfIsMapToOdomComposedWithTheRobotsOdometry) {
  const fs::path out = work_dir() / "odom_run";
  const fs::path pipeline = write_pipeline("odom", ", odom_frame: odom");
  const fs::path received_path = work_dir() / "received_odom.txt";
  Child peer("exec " + kPeer + " --domain " + std::to_string(domain_) + " --out " + received_path.string() +
             " --transient-local --odom-tf odom:base_link --timeout 240 > " + (work_dir() / "peer_odom.log").string() + " 2>&1");
  const testing::CommandResult run =
      testing::run_command(kTether + " run " + pipeline.string() + " --no-progress --out " + out.string());
  ASSERT_EQ(run.exit_code, 0) << run.out;
  ASSERT_EQ(peer.wait(30.0), 0) << "the peer did not see tether come and go";
  const std::vector<nlohmann::json> frames = read_lines(out / "frames.jsonl");
  ASSERT_GT(frames.size(), 30u);
  std::map<long, const nlohmann::json*> frame_at;  // by stamp in ns
  for (const nlohmann::json& line : frames) frame_at[std::lround(line["stamp"].get<double>() * 1e9)] = &line;
  const std::vector<Received> tf = of_kind(read_received(received_path), "tf");
  EXPECT_EQ(of_kind(read_received(received_path), "odom").size(), frames.size());
  // The peer's odometry (ros2_peer --odom-tf): x = 0.1 t, yaw = 0.05 t, published at 0.07 s steps,
  // so most frames need the interpolation between two of them.
  double worst = 0.0;
  for (const Received& t : tf) {
    EXPECT_EQ(t.words[0], "map");
    EXPECT_EQ(t.words[1], "odom");
    const auto at = frame_at.find(std::lround(t.stamp * 1e9));
    ASSERT_NE(at, frame_at.end()) << "a transform at " << t.stamp << " s, no frame there";
    Isometry3 T_map_odom = Isometry3::Identity();
    T_map_odom.translation() = Vector3(t.number(2), t.number(3), t.number(4));
    T_map_odom.linear() = Eigen::Quaterniond(t.number(8), t.number(5), t.number(6), t.number(7)).toRotationMatrix();
    Isometry3 T_odom_base = Isometry3::Identity();
    T_odom_base.translation() = Vector3(0.1 * t.stamp, 0, 0);
    T_odom_base.linear() = Eigen::AngleAxisd(0.05 * t.stamp, Vector3::UnitZ()).toRotationMatrix();
    Isometry3 T_map_base = Isometry3::Identity();
    T_map_base.translation() = vec3((*at->second)["position"]);
    T_map_base.linear() = quat((*at->second)["orientation"]).normalized().toRotationMatrix();
    const Isometry3 error = T_map_base.inverse() * T_map_odom * T_odom_base;
    worst = std::max(worst, error.translation().norm());
    EXPECT_LT(error.translation().norm(), 1e-9) << "at " << t.stamp << " s";
    EXPECT_LT(Eigen::AngleAxisd(error.linear()).angle(), 1e-9) << "at " << t.stamp << " s";
  }
  // wait_for_subscribers waits for the robot's odometry on /tf too: every frame has its transform.
  EXPECT_EQ(tf.size(), frames.size());
  std::printf("%zu of %zu frames with map -> odom, worst composition error %.3g m\n", tf.size(), frames.size(), worst);
}

// The simulated recording as the peer replays it (ros2_peer --replay): the dataset's scans in the
// compact PointCloud2 layout (x y z, time), its IMU samples, its extrinsic on /tf_static.
void write_replay(const fs::path& dataset, const fs::path& manifest_path) {
  std::vector<double> stamps;
  {
    std::ifstream in(dataset / "scans" / "stamps.txt");
    for (double t; in >> t;) stamps.push_back(t);
  }
  ASSERT_FALSE(stamps.empty());
  const auto imu = read_imu_csv((dataset / "imu.csv").string());
  ASSERT_TRUE(imu.is_ok()) << imu.status().message();
  std::vector<std::pair<double, std::string>> lines;
  for (const ImuSample& s : imu.value()) {
    char line[512];
    std::snprintf(line, sizeof(line), "imu %.17g %.17g %.17g %.17g %.17g %.17g %.17g imu", s.stamp, s.acc.x(), s.acc.y(),
                  s.acc.z(), s.gyro.x(), s.gyro.y(), s.gyro.z());
    lines.emplace_back(s.stamp, line);
  }
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu", i);
    auto cloud = read_point_cloud((dataset / "scans" / (std::string(name) + ".pcd")).string());
    ASSERT_TRUE(cloud.is_ok()) << cloud.status().message();
    cloud.value().stamp = stamps[i];
    const PackedCloud packed = packed_layout(cloud.value(), PointLayout::kCompact);
    std::vector<std::uint8_t> bytes(packed.row_step);
    ASSERT_TRUE(pack_points(cloud.value(), PointLayout::kCompact, packed, bytes.data(), "test"));
    const fs::path file = manifest_path.parent_path() / (std::string(name) + ".points");
    std::ofstream out(file, std::ios::binary);
    out << packed.width << ' ' << packed.point_step << ' ' << packed.fields.size();
    for (const PointFieldSpec& f : packed.fields)
      out << ' ' << f.name << ' ' << f.offset << ' ' << static_cast<int>(f.datatype) << ' ' << f.count;
    out << '\n';
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    // At equal stamps the IMU sample goes first, as the dataset source hands them on.
    char stamp[64];
    std::snprintf(stamp, sizeof(stamp), "%.17g", stamps[i]);
    lines.emplace_back(std::nextafter(stamps[i], INFINITY), "scan " + std::string(stamp) + " " + file.string() + " lidar");
  }
  std::stable_sort(lines.begin(), lines.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  // The extrinsic: dataset.yaml's T_imu_lidar [x y z qx qy qz qw], imu -> lidar.
  std::ifstream yaml(dataset / "dataset.yaml");
  std::string extrinsic;
  for (std::string line; std::getline(yaml, line);)
    if (line.rfind("T_imu_lidar:", 0) == 0) extrinsic = line.substr(line.find('[') + 1, line.find(']') - line.find('[') - 1);
  ASSERT_FALSE(extrinsic.empty());
  for (char& c : extrinsic)
    if (c == ',') c = ' ';
  std::ofstream manifest(manifest_path);
  manifest << "tf_static imu lidar " << extrinsic << "\n";
  for (const auto& l : lines) manifest << l.second << "\n";
}

/// What the source tests share, made once: 8 s of indoor_easy as a dataset, its replay manifest,
/// the first reference pose, the live pipelines and the offline run on the dataset.
struct Recording {
  fs::path sim, manifest;
  Isometry3 first_pose = Isometry3::Identity();
  std::vector<ReferencePose> offline;
};

std::string pose_numbers(const Isometry3& T, const char* separator) {
  const Eigen::Quaterniond q(T.linear());
  char text[256];
  std::snprintf(text, sizeof(text), "%.17g%s%.17g%s%.17g%s%.17g%s%.17g%s%.17g%s%.17g", T.translation().x(), separator,
                T.translation().y(), separator, T.translation().z(), separator, q.x(), separator, q.y(), separator, q.z(),
                separator, q.w());
  return text;
}

const Recording& recording() {
  static Recording r;
  static bool made = false;
  if (made) return r;
  made = true;
  r.sim = work_dir() / "sim";
  const testing::CommandResult sim =
      testing::run_command(kTether + " sim indoor_easy --duration 8 --no-progress --out " + r.sim.string());
  EXPECT_EQ(sim.exit_code, 0) << sim.out;
  fs::create_directories(work_dir() / "replay");
  r.manifest = work_dir() / "replay" / "manifest.txt";
  write_replay(r.sim, r.manifest);
  const auto truth = read_tum((r.sim / "groundtruth.tum").string());
  EXPECT_TRUE(truth.is_ok());
  if (!truth.is_ok()) return r;
  r.first_pose = truth.value().front().T_world_imu;
  const std::string common =
      "preprocess:\n  - { module: crop, min_range: 0.3, max_range: 6.0 }\n"
      "  - { module: voxel_grid, leaf: 0.08 }\n"
      "registration: { module: vgicp, resolution: 0.25 }\n"
      "estimator: { mode: tight, window: 3.0 }\n"
      "map: { path: " +
      (r.sim / "map.pcd").string() +
      " }\n"
      "sinks:\n  - { module: trajectory, path: trajectory.tum }\n";
  const std::string init = "init: { pose: [" + pose_numbers(r.first_pose, ", ") + "] }\n";
  Isometry3 wrong = r.first_pose;
  wrong.translation().x() += 2.5;
  std::ofstream(work_dir() / "offline.yaml") << "source: { module: dataset, path: " << r.sim.string() << " }\n" << common << init;
  // Scans wait rather than being dropped (the machine may be busy): the comparison needs them all.
  const std::string live =
      "source: { module: ros2, end_after_idle: 5.0, max_pending_scans: 1000, sensor_qos: reliable,"
      " sensor_durability: transient_local, points_queue: 100, imu_queue: 5000 }\n";
  std::ofstream(work_dir() / "live.yaml") << live << common << init;
  std::ofstream(work_dir() / "wrong.yaml") << live << common << "  - { module: jsonl, udp: \"127.0.0.1:" << udp_port() << "\" }\n"
                                           << "init: { pose: [" << pose_numbers(wrong, ", ") << "] }\n";
  // With a global localizer, for the relocalize service (bbs4d as config/indoor_easy.yaml has it).
  std::ofstream(work_dir() / "relocalize.yaml")
      << live << common << "  - { module: jsonl, udp: \"127.0.0.1:" << udp_port() << "\" }\n"
      << "init: { pose: [" << pose_numbers(r.first_pose, ", ") << "] }\n"
      << "global: { module: bbs4d, max_points: 500 }\n";
  const testing::CommandResult offline = testing::run_command(kTether + " run " + (work_dir() / "offline.yaml").string() +
                                                              " --no-progress --out " + (work_dir() / "offline").string());
  EXPECT_EQ(offline.exit_code, 0) << offline.out;
  const auto poses = read_tum((work_dir() / "offline" / "trajectory.tum").string());
  EXPECT_TRUE(poses.is_ok());
  if (poses.is_ok()) r.offline = poses.value();
  return r;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// The worst distance of `live`'s poses from the offline run's at the same stamps, from `after` s on.
double worst_from_offline(const std::vector<ReferencePose>& live, const std::vector<ReferencePose>& offline, double after,
                          std::size_t& compared) {
  double worst = 0.0;
  compared = 0;
  for (const ReferencePose& p : live) {
    if (p.stamp < after) continue;
    const auto at = std::min_element(offline.begin(), offline.end(), [&](const ReferencePose& a, const ReferencePose& b) {
      return std::abs(a.stamp - p.stamp) < std::abs(b.stamp - p.stamp);
    });
    if (at == offline.end() || std::abs(at->stamp - p.stamp) > 1e-6) return INFINITY;
    worst = std::max(worst, (p.T_world_imu.translation() - at->T_world_imu.translation()).norm());
    ++compared;
  }
  return worst;
}

TEST_F(Ros2Dds, SourceOnThePeersSensorTopicsLocalizesAsTheOfflineRun) {
  const Recording& r = recording();
  ASSERT_GT(r.offline.size(), 60u);
  Child peer("exec " + kPeer + " --domain " + std::to_string(domain_) + " --replay " + r.manifest.string() +
             " --transient-local --timeout 120 > " + (work_dir() / "peer_replay.log").string() + " 2>&1");
  const testing::CommandResult live = testing::run_command(kTether + " run " + (work_dir() / "live.yaml").string() +
                                                           " --no-progress --out " + (work_dir() / "live").string());
  ASSERT_EQ(live.exit_code, 0) << live.out;
  EXPECT_EQ(peer.wait(30.0), 0) << read_text(work_dir() / "peer_replay.log");
  EXPECT_NE(live.out.find("extrinsic imu -> lidar from /tf_static"), std::string::npos) << live.out;
  const auto b = read_tum((work_dir() / "live" / "trajectory.tum").string());
  ASSERT_TRUE(b.is_ok());
  ASSERT_EQ(b.value().size(), r.offline.size());
  for (std::size_t i = 0; i < r.offline.size(); ++i) EXPECT_NEAR(b.value()[i].stamp, r.offline[i].stamp, 1e-6);
  std::size_t compared = 0;
  const double worst = worst_from_offline(b.value(), r.offline, -INFINITY, compared);
  EXPECT_LT(worst, 0.01);
  std::printf("%zu live poses, worst %.3g m from the offline run's\n", compared, worst);
}

// An operator's pose on /initialpose (RViz's 2D Pose Estimate) puts right a start 2.5 m off: from
// a few seconds after it, the live run tracks as the offline run does. The peer sends it once
// tether's first frames have come (sink/jsonl over UDP: from the wrong start), at 2 s of data or
// later.
TEST_F(Ros2Dds, SourceTakesAnOperatorsPoseOnInitialpose) {
  const Recording& r = recording();
  ASSERT_GT(r.offline.size(), 60u);
  const fs::path manifest = work_dir() / "replay" / "operator.txt";
  {
    std::ifstream in(r.manifest);
    std::ofstream out(manifest);
    bool sent = false;
    for (std::string line; std::getline(in, line);) {
      std::istringstream fields(line);
      std::string kind;
      double stamp = 0.0;
      fields >> kind >> stamp;
      if (!sent && kind != "tf_static" && stamp >= 2.0) {
        out << "initialpose 2 " << pose_numbers(r.first_pose, " ") << "\n";
        sent = true;
      }
      out << line << "\n";
    }
  }
  Child peer("exec " + kPeer + " --domain " + std::to_string(domain_) + " --replay " + manifest.string() + " --wait-udp " +
             std::to_string(udp_port()) + " --transient-local --timeout 120 > " + (work_dir() / "peer_operator.log").string() +
             " 2>&1");
  const fs::path out = work_dir() / "operator";
  const testing::CommandResult live =
      testing::run_command(kTether + " run " + (work_dir() / "wrong.yaml").string() + " --no-progress --out " + out.string());
  ASSERT_EQ(live.exit_code, 0) << live.out;
  EXPECT_EQ(peer.wait(30.0), 0) << read_text(work_dir() / "peer_operator.log");
  EXPECT_NE(live.out.find("an operator's pose on /initialpose"), std::string::npos) << live.out;
  const auto b = read_tum((out / "trajectory.tum").string());
  ASSERT_TRUE(b.is_ok());
  ASSERT_FALSE(b.value().empty());
  EXPECT_GT((b.value().front().T_world_imu.translation() - r.offline.front().T_world_imu.translation()).norm(), 2.0);
  std::size_t compared = 0;
  const double worst = worst_from_offline(b.value(), r.offline, 5.0, compared);
  EXPECT_LT(worst, 0.1);
  EXPECT_GE(compared, 25u);
  std::printf("after the operator's pose: %zu poses from 5 s on, worst %.3g m from the offline run's\n", compared, worst);
}

// The relocalize service (std_srvs/srv/Trigger on rq/tether_source/relocalizeRequest and
// rr/tether_source/relocalizeReply, with rmw_cyclonedds's request identity) called by the peer as
// a ROS 2 client would, once tether's first frames have come: the reply says success and carries
// the request's identity, and the session searches at the next frame (bbs4d).
TEST_F(Ros2Dds, SourceAnswersTheRelocalizeServiceAndTheSessionSearches) {
  const Recording& r = recording();
  ASSERT_GT(r.offline.size(), 60u);
  const fs::path manifest = work_dir() / "replay" / "relocalize.txt";
  {
    std::ifstream in(r.manifest);
    std::ofstream out(manifest);
    bool sent = false;
    for (std::string line; std::getline(in, line);) {
      std::istringstream fields(line);
      std::string kind;
      double stamp = 0.0;
      fields >> kind >> stamp;
      if (!sent && kind != "tf_static" && stamp >= 6.0) {
        out << "relocalize 6 /tether_source/relocalize\n";
        sent = true;
      }
      out << line << "\n";
    }
  }
  const fs::path peer_log = work_dir() / "peer_relocalize.log";
  Child peer("exec " + kPeer + " --domain " + std::to_string(domain_) + " --replay " + manifest.string() + " --wait-udp " +
             std::to_string(udp_port()) + " --transient-local --timeout 120 > " + peer_log.string() + " 2>&1");
  const fs::path out = work_dir() / "relocalize";
  const testing::CommandResult live = testing::run_command(kTether + " run " + (work_dir() / "relocalize.yaml").string() +
                                                           " --no-progress --out " + out.string());
  ASSERT_EQ(live.exit_code, 0) << live.out;
  EXPECT_EQ(peer.wait(30.0), 0) << read_text(peer_log);
  const std::string reply = read_text(peer_log);
  EXPECT_NE(reply.find("ros2_peer: relocalize reply 1 1 re-localization requested"), std::string::npos) << reply;
  EXPECT_NE(live.out.find("re-localization asked on /tether_source/relocalize"), std::string::npos) << live.out;
  EXPECT_NE(live.out.find("an operator asked for a re-localization: at the next frame"), std::string::npos) << live.out;
  const std::size_t attempt = live.out.find("re-localization attempt 1 ");
  const std::size_t relocalized = live.out.find("re-localized at ");
  EXPECT_TRUE(attempt != std::string::npos || relocalized != std::string::npos) << live.out;
  const auto b = read_tum((out / "trajectory.tum").string());
  ASSERT_TRUE(b.is_ok());
  EXPECT_EQ(b.value().size(), r.offline.size());
  const auto line_at = [](const std::string& text, std::size_t at) {
    return at == std::string::npos ? std::string("-") : text.substr(at, text.find('\n', at) - at);
  };
  std::printf("peer: %s\ntether: %s\ntether: %s\n", line_at(reply, reply.find("relocalize reply")).c_str(),
              line_at(live.out, attempt).c_str(), line_at(live.out, relocalized).c_str());
}

// The robot's sensor node dies (SIGKILL, no goodbye) and a new one takes over the topics: the run
// goes on with the new publisher's data, as the offline run.
TEST_F(Ros2Dds, SourceSurvivesThePeerKilledAndRestarted) {
  const Recording& r = recording();
  ASSERT_GT(r.offline.size(), 60u);
  const fs::path out = work_dir() / "restart";
  const fs::path first_log = work_dir() / "peer_first.log";
  Child first("exec " + kPeer + " --domain " + std::to_string(domain_) + " --replay " + r.manifest.string() +
              " --until 3.0 --hang --transient-local --timeout 120 > " + first_log.string() + " 2>&1");
  Child daemon("exec " + kTether + " run " + (work_dir() / "live.yaml").string() + " --no-progress --out " + out.string() +
               " > " + (work_dir() / "restart_daemon.log").string() + " 2>&1");
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (read_text(first_log).find("published") == std::string::npos && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_NE(read_text(first_log).find("published"), std::string::npos) << read_text(first_log);
  ::kill(-first.pid, SIGKILL);
  EXPECT_EQ(first.wait(5.0), -1);  // killed
  Child second("exec " + kPeer + " --domain " + std::to_string(domain_) + " --replay " + r.manifest.string() +
               " --from 3.0 --transient-local --timeout 120 > " + (work_dir() / "peer_second.log").string() + " 2>&1");
  EXPECT_EQ(second.wait(60.0), 0) << read_text(work_dir() / "peer_second.log");
  EXPECT_EQ(daemon.wait(60.0), 0) << read_text(work_dir() / "restart_daemon.log");
  const auto b = read_tum((out / "trajectory.tum").string());
  ASSERT_TRUE(b.is_ok());
  EXPECT_EQ(b.value().size(), r.offline.size());
  std::size_t compared = 0;
  const double worst = worst_from_offline(b.value(), r.offline, -INFINITY, compared);
  EXPECT_LT(worst, 0.01);
  EXPECT_GT(b.value().back().stamp, 7.0);
  std::printf("across the restart: %zu poses, worst %.3g m from the offline run's\n", compared, worst);
}

TEST_F(Ros2Dds, BadDomainAndTopicNamesAreRefusedNamingTheKey) {
  const fs::path pipeline = write_pipeline("bad_topic", ", odometry_topic: \"/odo m\"");
  // `tether run` configures the sinks before the first frame (`tether check` reads the table only).
  const testing::CommandResult topic =
      testing::run_command(kTether + " run " + pipeline.string() + " --no-progress --out " + (work_dir() / "bad").string());
  EXPECT_NE(topic.exit_code, 0);
  EXPECT_NE(topic.out.find("odometry_topic"), std::string::npos) << topic.out;
  EXPECT_NE(topic.out.find("not a ROS 2 topic name"), std::string::npos) << topic.out;
  const fs::path plain = write_pipeline("plain_check", "");
  const testing::CommandResult domain = testing::run_command("ROS_DOMAIN_ID=abc " + kTether + " run " + plain.string() +
                                                             " --no-progress --out " + (work_dir() / "bad").string());
  EXPECT_NE(domain.exit_code, 0);
  EXPECT_NE(domain.out.find("ROS_DOMAIN_ID"), std::string::npos) << domain.out;
  EXPECT_NE(domain.out.find("domain_id"), std::string::npos) << domain.out;
}

}  // namespace
}  // namespace tether
