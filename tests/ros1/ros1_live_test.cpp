// The ROS 1 daemon against real ROS: a real rosmaster on a free loopback port, a simulated bag
// replayed by ROS's own rospy at its record times (tests/ros1/replay_bag.py), `tether run` with
// source/ros1 and sink/ros1 as its own process, and rospy recording what it publishes
// (tests/ros1/record_topics.py).
//  - The live poses are the offline run's on the same bag; Odometry, the pose, TF and diagnostics
//    are on their topics, with symmetric positive definite covariances.
//  - The lidar silent for 2 s while the IMU goes on, or both silent: tracking goes on after it;
//    the lidar's silence is on /diagnostics as no_scans, an ERROR.
//  - Replayed faster than it can follow, the oldest scans are dropped and counted.
//  - Replayed in a loop (stamps jump back), the session resets once and tracks the second pass.
//  - An operator's pose on /initialpose restarts tracking there; the relocalize service reaches
//    the session.
//  - SIGINT stops the daemon cleanly (exit 0, the summary written); no master is a clear error.
#include "common/run_command.hpp"

#include <tether/io.hpp>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace tether {
namespace {

namespace fs = std::filesystem;

const std::string kTether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
const std::string kScripts = std::string(TETHER_SOURCE_DIR) + "/tests/ros1/";

fs::path work_dir() { return fs::temp_directory_path() / ("tether_ros1_test_" + std::to_string(::getpid())); }

int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t n = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  ::close(fd);
  return ntohs(a.sin_port);
}

bool port_open(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  ::close(fd);
  return ok;
}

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
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    kill_all(SIGKILL);
    return -1;
  }
  void kill_all(int signal) {
    if (pid > 0) ::kill(-pid, signal);
  }
  ~Child() {
    if (pid > 0) {
      kill_all(SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
};

// A trajectory as the sink wrote it, stamps in the order written: after a reset (a bag looping) they
// jump back, which read_tum() refuses in a reference trajectory.
std::vector<ReferencePose> read_written_tum(const fs::path& path) {
  std::vector<ReferencePose> poses;
  std::ifstream in(path);
  double t, x, y, z, qx, qy, qz, qw;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    if (!(fields >> t >> x >> y >> z >> qx >> qy >> qz >> qw)) continue;
    ReferencePose p;
    p.stamp = t;
    p.T_world_imu.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    p.T_world_imu.translation() = Vector3(x, y, z);
    poses.push_back(p);
  }
  return poses;
}

std::vector<nlohmann::json> read_lines(const fs::path& path) {
  std::vector<nlohmann::json> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

class Ros1Live : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::create_directories(work_dir());
    port_ = free_port();
    master_uri_ = "http://127.0.0.1:" + std::to_string(port_);
    ::setenv("ROS_MASTER_URI", master_uri_.c_str(), 1);
    ::setenv("ROS_HOSTNAME", "127.0.0.1", 1);
    master_ = new Child("exec rosmaster --core -p " + std::to_string(port_) + " > " + (work_dir() / "master.log").string() +
                        " 2>&1");
    for (int i = 0; i < 100 && !port_open(port_); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ASSERT_TRUE(port_open(port_)) << "rosmaster did not start";
    const std::string sim = kTether + " sim indoor_easy --duration 8 --no-progress --format bag --record-set compression=none";
    ASSERT_EQ(testing::run_command(sim + " --out " + (work_dir() / "sim").string()).exit_code, 0);
    // The first reference pose starts both runs (a live source has no reference).
    const testing::CommandResult pose = testing::run_command(
        "/usr/bin/python3 -c \"import rosbag; m = next(rosbag.Bag('" + bag() +
            "').read_messages(topics=['/reference']))[1].pose.pose; p, q = m.position, m.orientation; "
            "print('[%r, %r, %r, %r, %r, %r, %r]' % (p.x, p.y, p.z, q.x, q.y, q.z, q.w))\"",
        false);
    ASSERT_EQ(pose.exit_code, 0);
    const std::string common = "preprocess:\n  - { module: deskew }\n  - { module: voxel_grid, leaf: 0.1 }\n"
                               "registration: { module: vgicp, resolution: 0.5 }\n"
                               "estimator: { mode: tight, window: 3.0 }\n"
                               "map: { path: " + (work_dir() / "sim" / "map.pcd").string() + " }\n"
                               "init: { pose: " + pose.out.substr(0, pose.out.find('\n')) + " }\n";
    std::ofstream(work_dir() / "offline.yaml") << "source: { module: rosbag, path: " << bag() << " }\n"
                                               << common << "sinks:\n  - { module: trajectory, path: trajectory.tum }\n";
    // The tests that compare with the offline run must not drop a scan when the machine is busy
    // (CTest runs other tests beside them): they let the scans wait. The default is what
    // BehindTheSensor... tests, with live_default.yaml.
    std::ofstream(work_dir() / "live.yaml") << "source: { module: ros1, end_after_idle: 3.0, max_pending_scans: 1000 }\n"
                                            << common
                                            << "sinks:\n  - { module: trajectory, path: trajectory.tum }\n"
                                               "  - { module: ros1 }\n";
    std::ofstream(work_dir() / "live_default.yaml") << "source: { module: ros1, end_after_idle: 3.0 }\n"
                                            << common
                                            << "sinks:\n  - { module: trajectory, path: trajectory.tum }\n"
                                               "  - { module: ros1 }\n"
                                               "  - { module: jsonl, path: frames.jsonl }\n";
    // Started 2.5 m off, to be put right by an operator's pose (the sensor is at rest for 5 s).
    first_pose_ = pose.out.substr(0, pose.out.find('\n'));
    const double x = std::stod(first_pose_.substr(1));
    std::string wrong = common;
    const std::size_t at = wrong.find("init: { pose: [") + 15;
    wrong.replace(at, wrong.find(',', at) - at, std::to_string(x + 2.5));
    std::ofstream(work_dir() / "wrong.yaml") << "source: { module: ros1, end_after_idle: 3.0, max_pending_scans: 1000 }\n" << wrong
                                             << "sinks:\n  - { module: trajectory, path: trajectory.tum }\n";
    const testing::CommandResult offline = testing::run_command(kTether + " run " + (work_dir() / "offline.yaml").string() +
                                                                " --no-progress --out " + (work_dir() / "offline").string());
    ASSERT_EQ(offline.exit_code, 0) << offline.out;
  }
  static void TearDownTestSuite() {
    delete master_;
    master_ = nullptr;
    fs::remove_all(work_dir());
  }

  static std::string bag() { return (work_dir() / "sim" / "indoor_easy.bag").string(); }

  /// Runs the daemon on live.yaml into `out` while the bag is replayed (`replay_options`), with
  /// rospy recording its topics; returns the daemon's exit status.
  static int live_run(const std::string& out, const std::string& replay_options, std::string* log = nullptr,
                      const std::string& pipeline = "live.yaml") {
    const fs::path dir = work_dir() / out;
    fs::create_directories(dir);
    Child recorder("exec /usr/bin/python3 " + kScripts + "record_topics.py " + (dir / "topics.jsonl").string() +
                   " --seconds 60 > " + (dir / "recorder.log").string() + " 2>&1");
    Child daemon("exec " + kTether + " run " + (work_dir() / pipeline).string() + " --no-progress --out " + dir.string() +
                 " > " + (dir / "daemon.log").string() + " 2>&1");
    // Both subscribed before the first message: rospy says so, and the daemon's source logs that it
    // has subscribed (then waits for the first messages and the extrinsic).
    const auto contains = [](const fs::path& file, const std::string& text) {
      std::ifstream in(file);
      const std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      return all.find(text) != std::string::npos;
    };
    for (int i = 0; i < 300 && !(contains(dir / "recorder.log", "ready") && contains(dir / "daemon.log", "subscribed; waiting")); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the publishers' connections to the recorder
    const testing::CommandResult replay = testing::run_command(
        "/usr/bin/python3 " + kScripts + "replay_bag.py " + bag() + " --topics /points /imu /tf_static " + replay_options);
    EXPECT_EQ(replay.exit_code, 0) << replay.out;
    const int status = daemon.wait(30.0);
    recorder.kill_all(SIGTERM);
    recorder.wait(5.0);
    if (log != nullptr) {
      std::ifstream in(dir / "daemon.log");
      log->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    return status;
  }

  static int port_;
  static std::string master_uri_, first_pose_;
  static Child* master_;
};

int Ros1Live::port_ = 0;
std::string Ros1Live::master_uri_, Ros1Live::first_pose_;
Child* Ros1Live::master_ = nullptr;

TEST_F(Ros1Live, LivePosesAreTheOfflineRunsOnTheirTopics) {
  std::string log;
  ASSERT_EQ(live_run("live", "", &log), 0) << log;
  EXPECT_NE(log.find("extrinsic imu -> lidar from /tf_static"), std::string::npos) << log;
  EXPECT_NE(log.find("dropped: 0 scans (behind), 0 late messages"), std::string::npos) << log;
  auto offline = read_tum((work_dir() / "offline" / "trajectory.tum").string());
  auto live = read_tum((work_dir() / "live" / "trajectory.tum").string());
  ASSERT_TRUE(offline && live);
  ASSERT_EQ(live->size(), offline->size());
  for (std::size_t i = 0; i < live->size(); ++i) {
    EXPECT_NEAR(live->at(i).stamp, offline->at(i).stamp, 1e-9);
    EXPECT_LT((live->at(i).T_world_imu.translation() - offline->at(i).T_world_imu.translation()).norm(), 0.01) << "pose " << i;
  }
  const std::vector<nlohmann::json> topics = read_lines(work_dir() / "live" / "topics.jsonl");
  std::size_t odometry = 0, poses = 0, tf = 0, ok = 0;
  for (const nlohmann::json& m : topics) {
    if (m["topic"] == "odometry") {
      ++odometry;
      EXPECT_EQ(m["frame"], "map");
      EXPECT_EQ(m["child"], "base_link");
      Matrix6 C;
      for (int r = 0; r < 6; ++r)
        for (int c = 0; c < 6; ++c) C(r, c) = m["covariance"][6 * r + c];
      EXPECT_LT((C - C.transpose()).norm(), 1e-9 * C.norm());
      EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6>(C).eigenvalues().minCoeff(), 0.0);
    } else if (m["topic"] == "pose") {
      ++poses;
    } else if (m["topic"] == "tf" && m["frame"] == "map" && m["child"] == "base_link") {
      ++tf;
    } else if (m["topic"] == "diagnostics" && m["name"] == "tether: localization") {
      ok += m["level"] == 0 && m["message"] == "tracking_on_map";
    }
  }
  // What rospy heard: every frame but the first few. The sink advertises once the source is
  // configured, which is when the first messages came; frames published before rospy's connection
  // to it is made are not for it, as ROS 1 goes (no latching).
  EXPECT_GE(odometry + 5, live->size());
  EXPECT_LE(odometry, live->size());
  EXPECT_GE(poses + 5, live->size());
  EXPECT_GE(tf, live->size() * 9 / 10);
  EXPECT_GE(ok, live->size() * 9 / 10);
}

// The lidar driver silent for 2 s (restarted, say) while the IMU goes on.
TEST_F(Ros1Live, TrackingGoesOnAfterTheLidarWasSilent) {
  std::string log;
  ASSERT_EQ(live_run("gap", "--skip-after 3.0 --resume-after 5.0 --skip-topics /points", &log), 0) << log;
  auto live = read_tum((work_dir() / "gap" / "trajectory.tum").string());
  auto offline = read_tum((work_dir() / "offline" / "trajectory.tum").string());
  ASSERT_TRUE(live && offline);
  std::size_t after = 0;
  for (const ReferencePose& p : *live) {
    if (p.stamp < 6.0) continue;
    ++after;
    const auto truth = std::min_element(offline->begin(), offline->end(), [&](const ReferencePose& a, const ReferencePose& b) {
      return std::abs(a.stamp - p.stamp) < std::abs(b.stamp - p.stamp);
    });
    EXPECT_LT((p.T_world_imu.translation() - truth->T_world_imu.translation()).norm(), 0.1) << "at " << p.stamp;
  }
  EXPECT_GE(after, 15u) << log;
  // The silence was said: no_scans (ERROR) on /diagnostics once a second from 1 s into it.
  std::size_t no_scans = 0;
  for (const nlohmann::json& m : read_lines(work_dir() / "gap" / "topics.jsonl"))
    if (m["topic"] == "diagnostics" && m["message"] == "no_scans") no_scans += m["level"] == 2;
  EXPECT_GE(no_scans, 1u) << log;
  EXPECT_LE(no_scans, 2u) << log;
  EXPECT_NE(log.find("no scan for 1.0 s of IMU time"), std::string::npos) << log;
}

// Both streams silent for 2 s (the whole sensor stack restarted): the frames after it are deskewed
// with their own gyro (the state cannot be carried across the gap) and tracking goes on.
TEST_F(Ros1Live, TrackingResumesAfterTheImuWasSilentToo) {
  std::string log;
  ASSERT_EQ(live_run("imu_gap", "--skip-after 3.0 --resume-after 5.0", &log), 0) << log;
  EXPECT_NE(log.find("IMU gap of 2.00 s"), std::string::npos) << log;
  auto live = read_tum((work_dir() / "imu_gap" / "trajectory.tum").string());
  auto offline = read_tum((work_dir() / "offline" / "trajectory.tum").string());
  ASSERT_TRUE(live && offline);
  std::size_t after = 0;
  for (const ReferencePose& p : *live) {
    if (p.stamp < 5.0) continue;
    ++after;
    const auto truth = std::min_element(offline->begin(), offline->end(), [&](const ReferencePose& a, const ReferencePose& b) {
      return std::abs(a.stamp - p.stamp) < std::abs(b.stamp - p.stamp);
    });
    EXPECT_LT((p.T_world_imu.translation() - truth->T_world_imu.translation()).norm(), 0.1) << "at " << p.stamp;
  }
  EXPECT_GE(after, 25u) << log;
}

// Replayed 4 times faster than it was recorded, the estimator cannot keep up: the oldest waiting
// scans are dropped and counted (never an IMU sample), the queue stays bounded, and what is
// processed is still tracked on the map.
TEST_F(Ros1Live, BehindTheSensorTheOldestScansAreDroppedAndCounted) {
  std::string log;
  ASSERT_EQ(live_run("fast", "--rate 4", &log, "live_default.yaml"), 0) << log;
  const std::size_t at = log.find("dropped: ");
  ASSERT_NE(at, std::string::npos) << log;
  const long dropped = std::stol(log.substr(at + 9));
  auto live = read_tum((work_dir() / "fast" / "trajectory.tum").string());
  auto offline = read_tum((work_dir() / "offline" / "trajectory.tum").string());
  ASSERT_TRUE(live && offline);
  // Every scan is processed or counted: dropped behind the estimator, or lost before it in roscpp's
  // subscriber queue (which the header's sequence numbers tell).
  const std::size_t received_at = log.find("received ");
  ASSERT_NE(received_at, std::string::npos) << log;
  const long received = std::stol(log.substr(received_at + 9));
  const std::size_t lost_at = log.find("IMU samples; ");
  ASSERT_NE(lost_at, std::string::npos) << log;
  const long lost = std::stol(log.substr(lost_at + 13));
  EXPECT_GT(dropped, 0) << log;
  EXPECT_EQ(received + lost, static_cast<long>(offline->size())) << log;
  EXPECT_EQ(static_cast<long>(live->size()) + dropped, received) << log;
  EXPECT_NE(log.find("scans and 1601 IMU samples"), std::string::npos) << log;  // no IMU sample lost or dropped
  EXPECT_NE(log.find("tracking_on_map " + std::to_string(live->size())), std::string::npos) << log;
  // The drops reach every output, and the queue stays bounded: a scan waits for at most the
  // max_pending_scans (3) before it and the one in the estimator, not for a queue that grows.
  const std::vector<nlohmann::json> frames = read_lines(work_dir() / "fast" / "frames.jsonl");
  ASSERT_EQ(frames.size(), live->size());
  EXPECT_EQ(frames.back()["dropped_scans"].get<long>(), dropped);
  double max_work = 0.0, max_latency = 0.0;
  for (std::size_t i = 10; i < frames.size(); ++i) {  // the first wait while the accelerometer unit is learnt
    max_work = std::max(max_work, frames[i]["frame_ms"].get<double>());
    max_latency = std::max(max_latency, frames[i]["latency_ms"].get<double>());
  }
  EXPECT_GT(max_latency, 0.0);
  EXPECT_LT(max_latency, 5.0 * max_work + 250.0) << "the frame's work is at most " << max_work << " ms";
}

// The bag replayed twice from the same publishers (rosbag play --loop): its stamps jump 8 s back,
// the source starts the stream over, the session resets, and the second pass starts from the
// pipeline's init.pose again and is tracked as the first was.
TEST_F(Ros1Live, ABagLoopingResetsTheSessionOnceAndTracksTheSecondPass) {
  std::string log;
  ASSERT_EQ(live_run("loop", "--loops 2", &log), 0) << log;
  EXPECT_NE(log.find("the stream started over"), std::string::npos) << log;
  EXPECT_NE(log.find("the session starts over (reset 1)"), std::string::npos) << log;
  EXPECT_EQ(log.find("(reset 2)"), std::string::npos) << log;
  std::ifstream summary_in(work_dir() / "loop" / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(summary_in);
  EXPECT_EQ(summary["live"]["resets"], 1) << summary.dump();
  const std::vector<ReferencePose> looped = read_written_tum(work_dir() / "loop" / "trajectory.tum");
  const std::vector<ReferencePose>* live = &looped;
  auto offline = read_tum((work_dir() / "offline" / "trajectory.tum").string());
  ASSERT_TRUE(offline && !looped.empty());
  std::size_t jumps = 0, second = 0;
  for (std::size_t i = 0; i < live->size(); ++i) {
    const ReferencePose& p = live->at(i);
    if (i > 0 && p.stamp < live->at(i - 1).stamp) ++jumps;
    second += jumps;
    const auto truth = std::min_element(offline->begin(), offline->end(), [&](const ReferencePose& a, const ReferencePose& b) {
      return std::abs(a.stamp - p.stamp) < std::abs(b.stamp - p.stamp);
    });
    EXPECT_LT((p.T_world_imu.translation() - truth->T_world_imu.translation()).norm(), 0.1) << "at " << p.stamp << ", pass " << jumps + 1;
  }
  EXPECT_EQ(jumps, 1u);
  EXPECT_GE(second, offline->size() * 9 / 10) << log;
}

// Started 2.5 m off with no localizer, the daemon is put right by an operator's pose on
// /initialpose (as RViz's 2D Pose Estimate sends it, here with rostopic): it restarts there and
// tracks the rest of the run as the offline run does.
TEST_F(Ros1Live, AnOperatorsPoseRestartsTrackingThere) {
  const fs::path dir = work_dir() / "operator";
  fs::create_directories(dir);
  Child daemon("exec " + kTether + " run " + (work_dir() / "wrong.yaml").string() + " --no-progress --out " + dir.string() +
               " > " + (dir / "daemon.log").string() + " 2>&1");
  const auto daemon_says = [&](const std::string& text) {
    std::ifstream in(dir / "daemon.log");
    const std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return all.find(text) != std::string::npos;
  };
  for (int i = 0; i < 300 && !daemon_says("subscribed; waiting"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  Child replay("exec /usr/bin/python3 " + kScripts + "replay_bag.py " + bag() + " --topics /points /imu /tf_static > " +
               (dir / "replay.log").string() + " 2>&1");
  std::this_thread::sleep_for(std::chrono::seconds(2));  // tracking from the wrong pose by now
  // x y z qx qy qz qw of the first reference pose (the IMU's: base_in_imu is identity).
  std::vector<double> v;
  for (std::size_t at = 1; at < first_pose_.size();) {
    std::size_t used = 0;
    v.push_back(std::stod(first_pose_.substr(at), &used));
    at += used + 2;
  }
  ASSERT_EQ(v.size(), 7u) << first_pose_;
  char message[512];
  std::snprintf(message, sizeof(message),
                "{header: {frame_id: map}, pose: {pose: {position: {x: %.9f, y: %.9f, z: %.9f}, orientation: {x: %.9f, y: %.9f, "
                "z: %.9f, w: %.9f}}, covariance: [0.25,0,0,0,0,0, 0,0.25,0,0,0,0, 0,0,0,0,0,0, 0,0,0,0,0,0, 0,0,0,0,0,0, "
                "0,0,0,0,0,0.07]}}",
                v[0], v[1], v[2], v[3], v[4], v[5], v[6]);
  const testing::CommandResult pub = testing::run_command(
      "rostopic pub -1 /initialpose geometry_msgs/PoseWithCovarianceStamped \"" + std::string(message) + "\"");
  EXPECT_EQ(pub.exit_code, 0) << pub.out;
  EXPECT_EQ(replay.wait(30.0), 0);
  EXPECT_EQ(daemon.wait(30.0), 0);
  std::ifstream in(dir / "daemon.log");
  const std::string log((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(log.find("an operator's pose: the estimator starts again at x"), std::string::npos) << log;
  auto live = read_tum((dir / "trajectory.tum").string());
  auto offline = read_tum((work_dir() / "offline" / "trajectory.tum").string());
  ASSERT_TRUE(live && offline);
  EXPECT_GT((live->front().T_world_imu.translation() - offline->front().T_world_imu.translation()).norm(), 2.0);
  const auto error_of = [&](const ReferencePose& p) {
    const auto truth = std::min_element(offline->begin(), offline->end(), [&](const ReferencePose& a, const ReferencePose& b) {
      return std::abs(a.stamp - p.stamp) < std::abs(b.stamp - p.stamp);
    });
    return (p.T_world_imu.translation() - truth->T_world_imu.translation()).norm();
  };
  // The operator's pose comes about 2 s into the data, later on a loaded machine (rostopic's own
  // start-up): the restart is the first pose back within 0.5 m (the pose given is the first
  // reference pose, where the sensor was at 0 s); from 2 s after it, every pose is the offline
  // run's within 0.1 m.
  const auto restart = std::find_if(live->begin(), live->end(), [&](const ReferencePose& p) { return error_of(p) < 0.5; });
  ASSERT_NE(restart, live->end()) << log;
  std::size_t checked = 0;
  for (auto p = restart; p != live->end(); ++p) {
    if (p->stamp < restart->stamp + 2.0) continue;
    EXPECT_LT(error_of(*p), 0.1) << "at " << p->stamp;
    ++checked;
  }
  EXPECT_GE(checked, 15u) << log;
}

// The relocalize service hands the request to the session, which says it has no `global:`
// localizer to search with, and goes on.
TEST_F(Ros1Live, TheRelocalizeServiceReachesTheSession) {
  const fs::path dir = work_dir() / "service";
  Child daemon("exec " + kTether + " run " + (work_dir() / "live.yaml").string() + " --no-progress --out " + dir.string() +
               " > " + (work_dir() / "service.log").string() + " 2>&1");
  Child replay("exec /usr/bin/python3 " + kScripts + "replay_bag.py " + bag() + " --topics /points /imu /tf_static > " +
               (work_dir() / "service_replay.log").string() + " 2>&1");
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const testing::CommandResult call = testing::run_command("rosservice call /tether/relocalize");
  EXPECT_EQ(call.exit_code, 0) << call.out;
  EXPECT_NE(call.out.find("success: True"), std::string::npos) << call.out;
  EXPECT_EQ(replay.wait(30.0), 0);
  EXPECT_EQ(daemon.wait(30.0), 0);
  std::ifstream in(work_dir() / "service.log");
  const std::string log((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(log.find("an operator asked for a re-localization: re-localization needs"), std::string::npos) << log;
}

TEST_F(Ros1Live, SigintStopsTheDaemonCleanly) {
  const fs::path dir = work_dir() / "sigint";
  Child daemon("exec " + kTether + " run " + (work_dir() / "live.yaml").string() + " --no-progress --out " + dir.string() +
               " > " + (work_dir() / "sigint.log").string() + " 2>&1");
  std::this_thread::sleep_for(std::chrono::seconds(3));  // configured, waiting for data
  const auto sent = std::chrono::steady_clock::now();
  ::kill(daemon.pid, SIGINT);
  EXPECT_EQ(daemon.wait(10.0), 0);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count(), 2.0);
  EXPECT_TRUE(fs::exists(dir / "summary.json"));
}

TEST_F(Ros1Live, NoMasterIsAClearError) {
  const std::string uri = "http://127.0.0.1:" + std::to_string(free_port());
  const testing::CommandResult r = testing::run_command("ROS_MASTER_URI=" + uri + " " + kTether + " run " +
                                                        (work_dir() / "live.yaml").string() + " --no-progress --out " +
                                                        (work_dir() / "nomaster").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("no ROS master at " + uri + " (start roscore, or set ROS_MASTER_URI)"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace tether
