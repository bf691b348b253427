// What `tether run`'s ROS 2 endpoints say about their types on the wire, as another participant
// discovers them: this test's own Cyclone participant (on a private domain, loopback only) reads
// the builtin DCPSPublication and DCPSSubscription topics, which carry each remote writer's and
// reader's USER_DATA as discovery (SEDP) brought it.
//  - ros_distro jazzy: sink/ros2's /odom writer has "typehash=RIHS01_3cc97dc7...;", the hash
//    rosidl generated for nav_msgs/msg/Odometry in Jazzy (ros2_type_hash_test's source), and the
//    graph's ros_discovery_info writer ParticipantEntitiesInfo's; source/ros2's readers of
//    /points and /imu PointCloud2's and Imu's;
//  - ros_distro humble: no USER_DATA (Humble has no type hashes).
#include <ros2_dds.hpp>
#include <type_hash.hpp>

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <thread>

namespace tether::ros2 {
namespace {

namespace fs = std::filesystem;

const std::string kTether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
constexpr const char* kOdometryHash = "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0";

fs::path work_dir() { return fs::temp_directory_path() / ("tether_ros2_user_data_" + std::to_string(::getpid())); }

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// `tether run <pipeline>` in a child process, its output in <name>.log.
struct TetherRun {
  pid_t pid = -1;
  fs::path log;
  TetherRun(const fs::path& pipeline, const std::string& name) : log(work_dir() / (name + ".log")) {
    const std::string out = (work_dir() / name).string();
    pid = ::fork();
    if (pid == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      ::execl(kTether.c_str(), kTether.c_str(), "run", pipeline.c_str(), "--no-progress", "--out", out.c_str(),
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  bool running() {
    int status = 0;
    if (pid > 0 && ::waitpid(pid, &status, WNOHANG) == pid) {
      exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      pid = -1;
    }
    return pid > 0;
  }
  /// Ends it as Ctrl-C would, SIGKILL after `seconds`.
  void interrupt(double seconds) {
    if (!running()) return;
    ::kill(pid, SIGINT);
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (running() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (running()) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
      pid = -1;
    }
  }
  ~TetherRun() { interrupt(5.0); }
  int exit_code = -1;
};

/// The discovered remote endpoints: topic name -> USER_DATA ("<none>" when it has none).
struct Discovered {
  std::map<std::string, std::string> writers, readers;
};

std::string user_data_of(const dds_qos_t* qos) {
  void* value = nullptr;
  std::size_t size = 0;
  if (qos == nullptr || !dds_qget_userdata(qos, &value, &size) || size == 0) {
    dds_free(value);
    return "<none>";
  }
  const std::string s(static_cast<const char*>(value), size);
  dds_free(value);
  return s;
}

void take_endpoints(dds_entity_t reader, std::map<std::string, std::string>& into) {
  void* samples[32] = {nullptr};
  dds_sample_info_t infos[32];
  const dds_return_t n = dds_take(reader, samples, infos, 32, 32);
  for (dds_return_t i = 0; i < n; ++i) {
    if (!infos[i].valid_data) continue;
    const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
    into[e->topic_name] = user_data_of(e->qos);
  }
  if (n > 0) dds_return_loan(reader, samples, n);
}

class Ros2UserData : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(work_dir());
    domain_ = 20 + static_cast<int>((::getpid() + 97) % 200);
    const fs::path cyclone = work_dir() / "cyclonedds.xml";
    std::ofstream(cyclone) << "<CycloneDDS><Domain id=\"any\"><General><Interfaces>"
                              "<NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
                              "<AllowMulticast>false</AllowMulticast></General>"
                              "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
                              "<MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
                              "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>\n";
    ::setenv("CYCLONEDDS_URI", ("file://" + cyclone.string()).c_str(), 1);
    ::setenv("ROS_DOMAIN_ID", std::to_string(domain_).c_str(), 1);
    participant_ = dds_create_participant(static_cast<dds_domainid_t>(domain_), nullptr, nullptr);
    ASSERT_GT(participant_, 0) << dds_strretcode(participant_);
    publications_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
    subscriptions_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
    ASSERT_GT(publications_, 0);
    ASSERT_GT(subscriptions_, 0);
  }
  void TearDown() override {
    if (participant_ > 0) dds_delete(participant_);
    if (std::getenv("TETHER_KEEP_TEST_DIR") == nullptr) fs::remove_all(work_dir());
  }

  /// Polls discovery until `done` holds or `seconds` passed.
  template <class Done>
  Discovered discover(double seconds, Done done) {
    Discovered d;
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      take_endpoints(publications_, d.writers);
      take_endpoints(subscriptions_, d.readers);
      if (done(d)) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return d;
  }

  /// A short sim run whose only ROS 2 output is /odom (no pose, TF or diagnostics topics), which
  /// waits up to 30 s for a subscriber: this test's reader.
  static fs::path sink_pipeline(const std::string& distro) {
    const fs::path path = work_dir() / ("sink_" + distro + ".yaml");
    std::ofstream(path) << "source: { module: sim, scenario: indoor_easy, duration: 2 }\n"
                           "preprocess:\n  - { module: crop, min_range: 0.3, max_range: 6.0 }\n"
                           "  - { module: voxel_grid, leaf: 0.08 }\n"
                           "registration: { module: vgicp, resolution: 0.25 }\n"
                           "estimator: { mode: tight, window: 3.0 }\n"
                           "init: { from_reference: true }\n"
                           "sinks:\n  - { module: ros2, ros_distro: "
                        << distro
                        << ", pose_topic: \"\", publish_tf: false, diagnostics: false,"
                           " wait_for_subscribers: 1, wait_timeout: 30 }\n";
    return path;
  }

  /// Counts the Odometry samples on /odom while the run goes, until it ends (at most `seconds`).
  int odometry_until_done(TetherRun& run, double seconds) {
    const dds_entity_t topic = dds_create_topic(participant_, &nav_msgs_msg_dds__Odometry__desc, "rt/odom", nullptr, nullptr);
    dds_qos_t* qos = ros_qos(Reliability::kReliable, Durability::kVolatile, 1000);
    const dds_entity_t reader = dds_create_reader(participant_, topic, qos, nullptr);
    dds_delete_qos(qos);
    int count = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      const bool running = run.running();
      void* samples[64] = {nullptr};
      dds_sample_info_t infos[64];
      const dds_return_t n = dds_take(reader, samples, infos, 64, 64);
      for (dds_return_t i = 0; i < n; ++i) count += infos[i].valid_data ? 1 : 0;
      if (n > 0) dds_return_loan(reader, samples, n);
      if (!running) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    dds_delete(reader);
    return count;
  }

  int domain_ = 0;
  dds_entity_t participant_ = 0, publications_ = 0, subscriptions_ = 0;
};

TEST_F(Ros2UserData, JazzySinkWritersAdvertiseTheirTypeHash) {
  TetherRun run(sink_pipeline("jazzy"), "sink_jazzy");
  const Discovered d = discover(
      30.0, [](const Discovered& x) { return x.writers.count("rt/odom") > 0 && x.writers.count("ros_discovery_info") > 0; });
  ASSERT_EQ(d.writers.count("rt/odom"), 1u) << read_text(run.log);
  // The published vector itself, and what type_hash.cpp computes: the same.
  EXPECT_EQ(d.writers.at("rt/odom"), std::string("typehash=") + kOdometryHash + ";");
  EXPECT_EQ(d.writers.at("rt/odom"), type_hash_user_data("nav_msgs/msg/Odometry"));
  ASSERT_EQ(d.writers.count("ros_discovery_info"), 1u);
  EXPECT_EQ(d.writers.at("ros_discovery_info"),
            "typehash=RIHS01_91a0593bacdcc50ea9bdcf849a938b128412cc1ea821245c663bcd26f83c295e;");
  EXPECT_EQ(d.writers.count("rt/pose"), 0u);  // pose_topic: "" makes none
  // That writer is the one that publishes: the run's odometry arrives and the run ends well.
  const int odometry = odometry_until_done(run, 120.0);
  EXPECT_FALSE(run.running());
  EXPECT_EQ(run.exit_code, 0) << read_text(run.log);
  EXPECT_GT(odometry, 10) << read_text(run.log);
  std::printf("/odom writer USER_DATA '%s', %d odometry messages taken\n", d.writers.at("rt/odom").c_str(), odometry);
}

TEST_F(Ros2UserData, HumbleSinkWritersHaveNoUserData) {
  TetherRun run(sink_pipeline("humble"), "sink_humble");
  const Discovered d = discover(
      30.0, [](const Discovered& x) { return x.writers.count("rt/odom") > 0 && x.writers.count("ros_discovery_info") > 0; });
  ASSERT_EQ(d.writers.count("rt/odom"), 1u) << read_text(run.log);
  EXPECT_EQ(d.writers.at("rt/odom"), "<none>");
  EXPECT_EQ(d.writers.at("ros_discovery_info"), "<none>");
  odometry_until_done(run, 120.0);
  EXPECT_EQ(run.exit_code, 0) << read_text(run.log);
}

TEST_F(Ros2UserData, JazzySourceReadersAdvertiseTheirTypeHash) {
  // source/ros2 waits for scans that never come here: it is interrupted once seen.
  const fs::path pipeline = work_dir() / "source_jazzy.yaml";
  std::ofstream(pipeline) << "source: { module: ros2, points_topic: /points, imu_topic: /imu, tf_static_topic: \"\","
                             " initial_pose_topic: /initialpose }\n"
                             "registration: { module: vgicp, resolution: 0.25 }\n"
                             "estimator: { mode: odometry }\n"
                             "sinks:\n  - { module: trajectory, path: trajectory.tum }\n";
  TetherRun run(pipeline, "source_jazzy");
  const Discovered d = discover(30.0, [](const Discovered& x) {
    return x.readers.count("rt/points") > 0 && x.readers.count("rt/imu") > 0 && x.readers.count("rt/initialpose") > 0;
  });
  EXPECT_TRUE(run.running()) << read_text(run.log);  // configured, waiting for scans
  run.interrupt(10.0);
  ASSERT_EQ(d.readers.count("rt/points"), 1u) << read_text(run.log);
  EXPECT_EQ(d.readers.at("rt/points"), "typehash=RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5;");
  ASSERT_EQ(d.readers.count("rt/imu"), 1u);
  EXPECT_EQ(d.readers.at("rt/imu"), "typehash=RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b;");
  ASSERT_EQ(d.readers.count("rt/initialpose"), 1u);
  EXPECT_EQ(d.readers.at("rt/initialpose"), "typehash=RIHS01_26432f9803e43727d3c8f668d1fdb3c630f548af631e2f4e31382371bfea3b6e;");
}

}  // namespace
}  // namespace tether::ros2
