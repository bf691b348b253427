// tether sim --format bag|mcap (recorder/rosbag, recorder/rosbag2): the bags hold exactly the
// events of the dataset folder that the same scenario writes. tether's own sources read them back
// bit for bit, extrinsic included; ROS's Python rosbag and Foxglove's MCAP and ROS 2 CDR libraries
// (every CRC checked, the summary and chunk indexes used) read the same messages; and `tether run`
// gives the very same trajectory from the folder, the bag and the MCAP file.
#include "common/run_command.hpp"
#include "modules/module_fixture.hpp"

#include <tether/dataset_writer.hpp>
#include <tether/source.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace tether {
namespace {

using test::make_configured;
namespace fs = std::filesystem;

fs::path work_dir() { return fs::temp_directory_path() / ("tether_recorder_test_" + std::to_string(::getpid())); }
const std::string kTether = std::string(TETHER_BINARY_DIR) + "/bin/tether";

int run(const std::string& cmd) { return std::system((cmd + " > /dev/null 2>&1").c_str()); }

struct Recording {
  std::string name;    ///< folder in work_dir()
  std::string module;  ///< source module that reads it
  std::string file;    ///< the recording in the folder
};

const std::vector<Recording>& recordings() {
  static const std::vector<Recording> r = {{"bag_lz4", "rosbag", "outdoor_01.bag"},
                                           {"bag_bz2", "rosbag", "outdoor_01.bag"},
                                           {"mcap_zstd", "rosbag2", "outdoor_01.mcap"},
                                           {"mcap_lz4", "rosbag2", "outdoor_01.mcap"},
                                           {"mcap_none", "rosbag2", "outdoor_01.mcap"}};
  return r;
}

std::string path_of(const Recording& r) { return (work_dir() / r.name / r.file).string(); }

class Recorders : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::create_directories(work_dir());
    const std::string sim = kTether + " sim outdoor_01 --duration 1.5 --threads 1 --no-progress";
    ASSERT_EQ(run(sim + " --out " + (work_dir() / "folder").string()), 0);
    for (const Recording& r : recordings()) {
      const std::string format = r.module == "rosbag" ? "bag" : "mcap";
      const std::string compression = r.name.substr(r.name.find('_') + 1);
      ASSERT_EQ(run(sim + " --format " + format + " --record-set compression=" + compression + " --out " +
                    (work_dir() / r.name).string()),
                0)
          << r.name;
    }
  }
  static void TearDownTestSuite() { fs::remove_all(work_dir()); }

  static Result<std::vector<Event>> events(const std::string& module, const std::string& yaml, SourceInfo* info = nullptr) {
    auto source = make_configured<Source>(module, yaml);
    if (!source) return source.status();
    if (info) *info = (*source)->info();
    std::vector<Event> out;
    for (;;) {
      Event e;
      const Status s = (*source)->next(e);
      if (s.code() == Status::Code::kEndOfStream) break;
      if (!s) return s;
      out.push_back(std::move(e));
    }
    return out;
  }

  static std::vector<Event> folder_events(SourceInfo* info = nullptr) {
    auto e = events("dataset", "path: " + (work_dir() / "folder").string() + "\n", info);
    EXPECT_TRUE(e) << e.status().message();
    return e ? *e : std::vector<Event>{};
  }

  static std::vector<nlohmann::json> lines_of(const std::string& command) {
    const testing::CommandResult r = testing::run_command(command, false);
    EXPECT_EQ(r.exit_code, 0) << command;
    std::vector<nlohmann::json> out;
    std::istringstream in(r.out);
    for (std::string line; std::getline(in, line);) {
      if (!line.empty()) out.push_back(nlohmann::json::parse(line));
    }
    return out;
  }
};

std::pair<long long, long long> sec_nsec(double stamp) {
  const double whole = std::floor(stamp);
  return {static_cast<long long>(whole), std::llround((stamp - whole) * 1e9)};
}

TEST_F(Recorders, TetherReadsBackEveryEventBitForBit) {
  SourceInfo folder_info;
  const std::vector<Event> folder = folder_events(&folder_info);
  ASSERT_GT(folder.size(), 300u);
  ASSERT_TRUE(folder_info.T_imu_lidar);
  for (const Recording& r : recordings()) {
    SCOPED_TRACE(r.name);
    SourceInfo info;
    auto got = events(r.module, "path: " + path_of(r) + "\nreference_topic: /reference\n", &info);
    ASSERT_TRUE(got) << got.status().message();
    ASSERT_TRUE(info.T_imu_lidar) << "no extrinsic from /tf_static";
    EXPECT_EQ(info.T_imu_lidar->matrix(), folder_info.T_imu_lidar->matrix());
    ASSERT_EQ(got->size(), folder.size());
    for (std::size_t i = 0; i < folder.size(); ++i) {
      const Event& a = folder[i];
      const Event& b = (*got)[i];
      ASSERT_EQ(a.index(), b.index()) << "event " << i;
      ASSERT_EQ(stamp_of(a), stamp_of(b)) << "event " << i;  // exactly: the simulator's stamps are whole nanoseconds
      if (const auto* sa = std::get_if<Scan>(&a)) {
        const PointCloud& ca = *sa->cloud;
        const PointCloud& cb = *std::get<Scan>(b).cloud;
        EXPECT_EQ(sa->index, std::get<Scan>(b).index);
        ASSERT_EQ(ca.points, cb.points) << "scan " << sa->index;
        ASSERT_EQ(ca.times, cb.times) << "scan " << sa->index;
        ASSERT_EQ(ca.intensities, cb.intensities) << "scan " << sa->index;
        ASSERT_EQ(ca.rings, cb.rings) << "scan " << sa->index;
      } else if (const auto* ia = std::get_if<ImuSample>(&a)) {
        ASSERT_EQ(ia->acc, std::get<ImuSample>(b).acc) << "event " << i;
        ASSERT_EQ(ia->gyro, std::get<ImuSample>(b).gyro) << "event " << i;
      } else if (const auto* ra = std::get_if<ReferencePose>(&a)) {
        ASSERT_EQ(ra->T_world_imu.matrix(), std::get<ReferencePose>(b).T_world_imu.matrix()) << "event " << i;
      }
    }
  }
}

// What ROS's rosbag and Foxglove's libraries decode: the folder's events, message for message.
void expect_messages_are_the_events(const std::vector<nlohmann::json>& messages, const std::vector<Event>& folder,
                                    const Isometry3& T_imu_lidar, const std::string& imu_type) {
  std::size_t k = 0;  // into folder
  bool saw_tf = false;
  for (const nlohmann::json& m : messages) {
    if (m.contains("summary")) continue;
    if (m.contains("transforms")) {
      ASSERT_EQ(m["transforms"].size(), 1u);
      const nlohmann::json& t = m["transforms"][0];
      EXPECT_EQ(t["parent"], "imu");
      EXPECT_EQ(t["child"], "lidar");
      const Eigen::Quaterniond q = tum_quaternion(T_imu_lidar.linear());
      EXPECT_EQ(t["translation"], nlohmann::json(std::vector<double>{T_imu_lidar.translation().x(), T_imu_lidar.translation().y(),
                                                                     T_imu_lidar.translation().z()}));
      EXPECT_EQ(t["rotation"], nlohmann::json(std::vector<double>{q.x(), q.y(), q.z(), q.w()}));
      saw_tf = true;
      continue;
    }
    ASSERT_LT(k, folder.size()) << "more messages than events";
    const Event& e = folder[k++];
    const auto [sec, nsec] = sec_nsec(stamp_of(e));
    ASSERT_EQ(m["stamp"][0].get<long long>(), sec) << m.dump();
    ASSERT_EQ(m["stamp"][1].get<long long>(), nsec) << m.dump();
    if (const auto* scan = std::get_if<Scan>(&e)) {
      ASSERT_EQ(m["topic"], "/points");
      const PointCloud& c = *scan->cloud;
      const nlohmann::json& cloud = m["cloud"];
      ASSERT_EQ(cloud["n"].get<std::size_t>(), c.size());
      EXPECT_EQ(cloud["frame"], "lidar");
      double x = 0, y = 0, z = 0, t = 0;
      for (std::size_t i = 0; i < c.size(); ++i) {
        x += c.points[i].x();
        y += c.points[i].y();
        z += c.points[i].z();
        if (c.has_times()) t += c.times[i];
      }
      EXPECT_EQ(cloud["sums"]["x"].get<double>(), x);
      EXPECT_EQ(cloud["sums"]["y"].get<double>(), y);
      EXPECT_EQ(cloud["sums"]["z"].get<double>(), z);
      if (c.has_times()) {
        EXPECT_EQ(cloud["sums"]["time"].get<double>(), t);
      }
    } else if (const auto* imu = std::get_if<ImuSample>(&e)) {
      ASSERT_EQ(m["type"], imu_type);
      EXPECT_EQ(m["acc"], nlohmann::json(std::vector<double>{imu->acc.x(), imu->acc.y(), imu->acc.z()}));
      EXPECT_EQ(m["gyro"], nlohmann::json(std::vector<double>{imu->gyro.x(), imu->gyro.y(), imu->gyro.z()}));
      EXPECT_EQ(m["orientation_covariance0"].get<double>(), -1.0);
    } else if (const auto* ref = std::get_if<ReferencePose>(&e)) {
      ASSERT_EQ(m["topic"], "/reference");
      const Vector3 p = ref->T_world_imu.translation();
      const Eigen::Quaterniond q = tum_quaternion(ref->T_world_imu.linear());
      EXPECT_EQ(m["position"], nlohmann::json(std::vector<double>{p.x(), p.y(), p.z()}));
      EXPECT_EQ(m["orientation"], nlohmann::json(std::vector<double>{q.x(), q.y(), q.z(), q.w()}));
      EXPECT_EQ(m["child"], "imu");
    }
  }
  EXPECT_EQ(k, folder.size()) << "fewer messages than events";
  EXPECT_TRUE(saw_tf) << "no /tf_static";
}

TEST_F(Recorders, RosbagsOwnPythonReaderSeesTheEvents) {
  SourceInfo info;
  const std::vector<Event> folder = folder_events(&info);
  for (const Recording& r : recordings()) {
    if (r.module != "rosbag") continue;
    SCOPED_TRACE(r.name);
    const auto messages =
        lines_of("/usr/bin/python3 " + std::string(TETHER_SOURCE_DIR) + "/tests/recorder/read_bag.py " + path_of(r));
    expect_messages_are_the_events(messages, folder, *info.T_imu_lidar, "sensor_msgs/Imu");
  }
}

TEST_F(Recorders, FoxglovesMcapAndCdrReadersSeeTheEvents) {
  SourceInfo info;
  const std::vector<Event> folder = folder_events(&info);
  for (const Recording& r : recordings()) {
    if (r.module != "rosbag2") continue;
    SCOPED_TRACE(r.name);
    const auto messages =
        lines_of(std::string(TETHER_NODE) + " " + TETHER_SOURCE_DIR + "/tests/rosbag2/read_mcap.js " + path_of(r));
    ASSERT_FALSE(messages.empty());
    expect_messages_are_the_events(messages, folder, *info.T_imu_lidar, "sensor_msgs/msg/Imu");
    const nlohmann::json& summary = messages.back()["summary"];
    EXPECT_EQ(summary["profile"], "ros2");
    EXPECT_EQ(summary["messages"], folder.size() + 1);
    EXPECT_EQ(summary["indexed_messages"], folder.size() + 1);  // found through the summary and chunk indexes
    EXPECT_EQ(summary["statistics_messages"], folder.size() + 1);
    const std::string compression = r.name.substr(r.name.find('_') + 1);
    for (const auto& c : summary["compression"]) EXPECT_EQ(c, compression == "none" ? "" : compression);
  }
}

TEST_F(Recorders, InspectSeesTheExtrinsic) {
  for (const Recording& r : recordings()) {
    SCOPED_TRACE(r.name);
    const testing::CommandResult out = testing::run_command(kTether + " inspect " + path_of(r));
    EXPECT_EQ(out.exit_code, 0) << out.out;
    EXPECT_NE(out.out.find("static transform imu -> lidar (-0.011, -0.023, 0.044) m"), std::string::npos) << out.out;
    EXPECT_NE(out.out.find("per-point time: time, float32 seconds relative to the header stamp"), std::string::npos) << out.out;
  }
}

// `point_layout: ouster | velodyne`: the drivers' points, read back by the sources as the folder's
// scans (the Ouster layout's t in whole nanoseconds), and described by inspect as those drivers'.
TEST_F(Recorders, TheDriversPointLayoutsReadBackAsTheScans) {
  const std::vector<Event> folder = folder_events();
  std::vector<const PointCloud*> scans;
  for (const Event& e : folder)
    if (const auto* scan = std::get_if<Scan>(&e)) scans.push_back(scan->cloud.get());
  ASSERT_GE(scans.size(), 5u);
  const struct {
    const char* format;
    const char* module;
    const char* file;
    const char* layout;
    const char* time_line;
  } cases[] = {{"bag", "rosbag", "outdoor_01.bag", "ouster", "per-point time: t, uint32 nanoseconds relative to the header stamp"},
               {"mcap", "rosbag2", "outdoor_01.mcap", "velodyne", "per-point time: time, float32 seconds relative"}};
  for (const auto& c : cases) {
    SCOPED_TRACE(std::string(c.format) + " " + c.layout);
    const fs::path dir = work_dir() / (std::string(c.format) + "_" + c.layout);
    ASSERT_EQ(run(kTether + " sim outdoor_01 --duration 0.5 --threads 1 --no-progress --format " + c.format +
                  " --record-set point_layout=" + c.layout + " --out " + dir.string()),
              0);
    const std::string path = (dir / c.file).string();
    const auto read = events(c.module, "path: " + path + "\n");
    ASSERT_TRUE(read) << read.status().message();
    std::size_t k = 0;
    for (const Event& e : *read) {
      const auto* scan = std::get_if<Scan>(&e);
      if (scan == nullptr) continue;
      ASSERT_LT(k, scans.size());
      const PointCloud& want = *scans[k++];
      const PointCloud& got = *scan->cloud;
      ASSERT_EQ(got.size(), want.size());
      EXPECT_EQ(got.stamp, want.stamp);
      ASSERT_TRUE(want.has_times());
      // The drivers' layouts always have these fields: zeros for a channel the scan lacks.
      ASSERT_TRUE(got.has_times() && got.has_rings() && got.has_intensities());
      for (std::size_t i = 0; i < want.size(); ++i) {
        ASSERT_EQ(got.points[i], want.points[i]) << i;
        ASSERT_EQ(got.rings[i], want.has_rings() ? want.rings[i] : 0) << i;
        ASSERT_EQ(got.intensities[i], want.has_intensities() ? want.intensities[i] : 0.0f) << i;
        ASSERT_NEAR(got.times[i], want.times[i], 1e-9) << i;
      }
    }
    EXPECT_GE(k, 5u);
    const testing::CommandResult inspect = testing::run_command(kTether + " inspect " + path);
    EXPECT_NE(inspect.out.find(c.time_line), std::string::npos) << inspect.out;
    EXPECT_NE(inspect.out.find(std::string(" x 1 points of ") + (std::string(c.layout) == "ouster" ? "48" : "32") + " bytes"),
              std::string::npos)
        << inspect.out;
  }
}

TEST_F(Recorders, ABadRecorderSettingIsAClearError) {
  const std::string sim =
      kTether + " sim outdoor_01 --duration 0.5 --threads 1 --no-progress --out " + (work_dir() / "bad").string();
  const testing::CommandResult unknown = testing::run_command(sim + " --format bag --record-set bogus=1");
  EXPECT_EQ(unknown.exit_code, 2) << unknown.out;
  EXPECT_NE(unknown.out.find("tether sim: recorder/rosbag: <--record-set>: bogus: unknown key 'bogus'; valid keys: path,"),
            std::string::npos)
      << unknown.out;
  const testing::CommandResult choice = testing::run_command(sim + " --format mcap --record-set compression=bz2");
  EXPECT_EQ(choice.exit_code, 2) << choice.out;
  EXPECT_NE(choice.out.find("recorder/rosbag2: <--record-set>: compression: 'bz2' is not one of: none, zstd, lz4"),
            std::string::npos)
      << choice.out;
}

}  // namespace
}  // namespace tether
