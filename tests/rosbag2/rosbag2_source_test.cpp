// source/rosbag2 on ROS 2 bags that other people's code wrote from a simulated dataset folder (a
// spinning LiDAR): MCAP by Foxglove's @mcap/core (chunks uncompressed, zstd and lz4; no chunks; no
// summary; cut short), SQLite 3 by Python's sqlite3, CDR by @foxglove/rosmsg2-serialization. The
// same events as the folder, and clear errors. Then real data in every storage: the Ouster frames
// of tests/data in every driver's layout, and KITTI scans with a real IMU (../shared/data).
#include "common/real_recordings.hpp"
#include "common/run_command.hpp"
#include "modules/module_fixture.hpp"

#include <tether/dataset_writer.hpp>
#include <tether/source.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace tether {
namespace {

using test::make_configured;
namespace fs = std::filesystem;

constexpr double kOffset = 1000.0;  // write_rosbag2.js shifts every stamp by this

fs::path work_dir() { return fs::temp_directory_path() / ("tether_rosbag2_test_" + std::to_string(::getpid())); }
int run(const std::string& cmd) { return std::system((cmd + " > /dev/null 2>&1").c_str()); }

class Rosbag2Source : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::create_directories(work_dir());
    const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
    ASSERT_EQ(run(tether + " sim outdoor_01 --duration 2.0 --threads 1 --no-progress --out " + dataset()), 0);
    const std::string writer =
        std::string(TETHER_NODE) + " " + TETHER_SOURCE_DIR + "/tests/rosbag2/write_rosbag2.js " + dataset();
    for (const std::string c : {"none", "zstd", "lz4"})
      ASSERT_EQ(run(writer + " " + bag(c + ".mcap") + " --format mcap --compression " + c), 0) << c;
    ASSERT_EQ(run(writer + " " + bag("flat.mcap") + " --format mcap --no-chunks"), 0);
    ASSERT_EQ(run(writer + " " + bag("robot.mcap") + " --format mcap --compression zstd --robot-frames"), 0);
    ASSERT_EQ(run(writer + " " + bag("nosummary.mcap") + " --format mcap --compression zstd --no-summary"), 0);
    ASSERT_EQ(run(writer + " " + bag("dump.jsonl") + " --format dump"), 0);
    ASSERT_EQ(run(std::string("python3 ") + TETHER_SOURCE_DIR + "/tests/rosbag2/make_db3.py " + bag("dump.jsonl") + " " +
                  bag("sqlite")),
              0);
  }
  static void TearDownTestSuite() { fs::remove_all(work_dir()); }

  static std::string dataset() { return (work_dir() / "dataset").string(); }
  static std::string bag(const std::string& name) { return (work_dir() / name).string(); }

  static std::vector<Event> events(const std::string& module, const std::string& yaml, Status* end = nullptr) {
    auto source = make_configured<Source>(module, yaml);
    EXPECT_TRUE(source) << source.status().message();
    std::vector<Event> out;
    if (!source) return out;
    for (;;) {
      Event e;
      const Status s = (*source)->next(e);
      if (!s) {
        if (end) {
          *end = s;
        } else {
          EXPECT_EQ(s.code(), Status::Code::kEndOfStream) << s.message();
        }
        break;
      }
      out.push_back(std::move(e));
    }
    return out;
  }

  // `b` is `a` shifted by kOffset, event for event (or its first b.size() events when a prefix).
  static void expect_same(const std::vector<Event>& a, const std::vector<Event>& b, bool prefix = false) {
    if (!prefix) {
      ASSERT_EQ(a.size(), b.size());
    }
    ASSERT_LE(b.size(), a.size());
    for (std::size_t i = 0; i < b.size(); ++i) {
      ASSERT_EQ(a[i].index(), b[i].index()) << "event " << i;
      ASSERT_NEAR(stamp_of(a[i]) + kOffset, stamp_of(b[i]), 1e-9) << "event " << i;
      if (const auto* sa = std::get_if<Scan>(&a[i])) {
        const auto& sb = std::get<Scan>(b[i]);
        EXPECT_EQ(sa->index, sb.index);
        ASSERT_EQ(sa->cloud->size(), sb.cloud->size()) << "scan " << sa->index;
        ASSERT_TRUE(sb.cloud->has_times());
        for (std::size_t k = 0; k < sa->cloud->size(); ++k) {
          ASSERT_EQ(sa->cloud->points[k], sb.cloud->points[k]) << "scan " << sa->index << " point " << k;
          ASSERT_NEAR(sa->cloud->times[k], sb.cloud->times[k], 1e-9);
        }
      } else if (const auto* ia = std::get_if<ImuSample>(&a[i])) {
        EXPECT_EQ(ia->acc, std::get<ImuSample>(b[i]).acc);
        EXPECT_EQ(ia->gyro, std::get<ImuSample>(b[i]).gyro);
      } else if (const auto* ra = std::get_if<ReferencePose>(&a[i])) {
        EXPECT_TRUE(ra->T_world_imu.isApprox(std::get<ReferencePose>(b[i]).T_world_imu, 1e-12));
      }
    }
  }
};

TEST_F(Rosbag2Source, SameEventsAsTheDatasetFolderInEveryStorage) {
  const std::vector<Event> folder = events("dataset", "path: " + dataset() + "\n");
  ASSERT_GT(folder.size(), 300u);
  for (const std::string b : {"none.mcap", "zstd.mcap", "lz4.mcap", "flat.mcap", "nosummary.mcap", "sqlite"}) {
    SCOPED_TRACE(b);
    expect_same(folder, events("rosbag2", "path: " + bag(b) + "\nreference_topic: /reference\n"));
  }
  // One .db3 file, not its folder: the same.
  expect_same(folder, events("rosbag2", "path: " + bag("sqlite/sqlite_0.db3") + "\nreference_topic: /reference\n"));
}

TEST_F(Rosbag2Source, AFileCutShortGivesWhatItHolds) {
  const std::vector<Event> folder = events("dataset", "path: " + dataset() + "\n");
  for (const std::string b : {"flat.mcap", "zstd.mcap"}) {  // a recording that was never closed
    SCOPED_TRACE(b);
    const std::string cut = bag("cut_" + b);
    fs::copy_file(bag(b), cut, fs::copy_options::overwrite_existing);
    fs::resize_file(cut, fs::file_size(cut) * 2 / 3);
    std::vector<Event> read = events("rosbag2", "path: " + cut + "\nreference_topic: /reference\n");
    EXPECT_GT(read.size(), folder.size() / 4);
    // Scans are recorded after their stamp: near the cut one may be missing while the IMU
    // samples stamped after it are there. Everything up to 0.2 s before the last is complete.
    ASSERT_FALSE(read.empty());
    const double horizon = stamp_of(read.back()) - 0.2;
    read.erase(std::find_if(read.begin(), read.end(), [&](const Event& e) { return stamp_of(e) > horizon; }), read.end());
    expect_same(folder, read, /*prefix=*/true);
  }
}

TEST_F(Rosbag2Source, StartAndDuration) {
  const std::vector<Event> cut = events("rosbag2", "path: " + bag("zstd.mcap") + "\nstart: 0.5\nduration: 1.0\n");
  ASSERT_FALSE(cut.empty());
  std::size_t scans = 0;
  for (const Event& e : cut) {
    EXPECT_GE(stamp_of(e), kOffset + 0.5 - 0.1);  // scans are recorded 0.05 s after their stamp
    EXPECT_LE(stamp_of(e), kOffset + 1.5 + 1e-9);
    scans += std::holds_alternative<Scan>(e);
  }
  EXPECT_NEAR(static_cast<double>(scans), 10.0, 1.0);
}

TEST_F(Rosbag2Source, ClearErrors) {
  auto missing = make_configured<Source>("rosbag2", "path: " + bag("zstd.mcap") + "\npoints_topic: /velodyne_points\n");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.status().message().find(
                "points_topic '/velodyne_points' is not in the bag; its topics:\n  /imu (sensor_msgs/msg/Imu)"),
            std::string::npos)
      << missing.status().message();
  auto wrong = make_configured<Source>("rosbag2", "path: " + bag("sqlite") + "\nreference_topic: /points\n");
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.status().message().find("'/points' is sensor_msgs/msg/PointCloud2, not nav_msgs/msg/Odometry"),
            std::string::npos)
      << wrong.status().message();
  const std::string not_a_bag = dataset() + "/imu.csv";
  auto garbage = make_configured<Source>("rosbag2", "path: " + not_a_bag + "\n");
  ASSERT_FALSE(garbage);
  EXPECT_NE(garbage.status().message().find(not_a_bag + ": neither an MCAP file nor an SQLite 3 database"), std::string::npos)
      << garbage.status().message();
  auto empty = make_configured<Source>("rosbag2", "path: " + dataset() + "/scans\n");
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.status().message().find("no metadata.yaml and no .db3 or .mcap file"), std::string::npos)
      << empty.status().message();
}

TEST_F(Rosbag2Source, InspectDescribesMcapAndSqliteBags) {
  const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
  for (const std::string b : {"zstd.mcap", "nosummary.mcap", "sqlite"}) {
    SCOPED_TRACE(b);
    const testing::CommandResult r = testing::run_command(tether + " inspect " + bag(b));
    EXPECT_EQ(r.exit_code, 0) << r.out;
    const std::string storage = b == "sqlite" ? "ROS 2 bag, SQLite 3, 1 file" : "ROS 2 bag, MCAP, 1 file";
    for (const std::string& expected :
         {storage, std::string("read by source/rosbag2"), std::string("sensor_msgs/msg/Imu"), std::string("401  200.00 Hz"),
          std::string("sensor_msgs/msg/PointCloud2"), std::string("fields x(float32) y(float32) z(float32) t(uint32)"),
          std::string("per-point time: t, uint32 nanoseconds relative to the header stamp; 0.0 .. 100.0 ms"),
          std::string("nav_msgs/msg/Odometry"), "  source:\n    module: rosbag2\n    path: " + bag(b) + "\n"}) {
      EXPECT_NE(r.out.find(expected), std::string::npos) << "no '" << expected << "' in:\n" << r.out;
    }
  }
  const testing::CommandResult bad = testing::run_command(tether + " inspect " + bag("dump.jsonl"));
  EXPECT_EQ(bad.exit_code, 2) << bad.out;
}

TEST_F(Rosbag2Source, ARobotsFramesGiveTheExtrinsicAndTheReference) {
  // As source/rosbag's test: /tf_static base_link -> imu and -> lidar; the reference as /tf
  // (map -> base_link) and as Odometry poses of base_link, carried to the IMU's frame.
  auto folder = make_configured<Source>("dataset", "path: " + dataset() + "\n");
  ASSERT_TRUE(folder) << folder.status().message();
  const Isometry3 T_imu_lidar = *(*folder)->info().T_imu_lidar;
  std::vector<ReferencePose> expected;
  for (const Event& e : events("dataset", "path: " + dataset() + "\n"))
    if (const auto* r = std::get_if<ReferencePose>(&e)) expected.push_back(*r);
  ASSERT_GT(expected.size(), 10u);
  for (const std::string reference : {"reference_topic: /tf\nreference_frame: base_link\n", "reference_topic: /reference\n"}) {
    SCOPED_TRACE(reference);
    const std::string yaml = "path: " + bag("robot.mcap") + "\n" + reference;
    auto source = make_configured<Source>("rosbag2", yaml);
    ASSERT_TRUE(source) << source.status().message();
    ASSERT_TRUE((*source)->info().T_imu_lidar);
    EXPECT_TRUE((*source)->info().T_imu_lidar->isApprox(T_imu_lidar, 1e-12));
    std::vector<ReferencePose> got;
    for (const Event& e : events("rosbag2", yaml))
      if (const auto* r = std::get_if<ReferencePose>(&e)) got.push_back(*r);
    ASSERT_EQ(got.size(), expected.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_NEAR(got[i].stamp, expected[i].stamp + kOffset, 1e-9);
      EXPECT_LT((got[i].T_world_imu.translation() - expected[i].T_world_imu.translation()).norm(), 1e-9) << "pose " << i;
      EXPECT_TRUE(got[i].T_world_imu.linear().isApprox(expected[i].T_world_imu.linear(), 1e-9)) << "pose " << i;
    }
  }
  auto unnamed = make_configured<Source>("rosbag2", "path: " + bag("robot.mcap") + "\nreference_topic: /tf\n");
  ASSERT_FALSE(unnamed);
  EXPECT_NE(unnamed.status().message().find("reference_topic /tf is a tf2_msgs/msg/TFMessage: reference_frame must name"),
            std::string::npos)
      << unnamed.status().message();
}

// Real data in every driver's layout, as source/rosbag's test: the OS1-128 frames and IMU of
// tests/data written as a dataset folder, then by Foxglove's MCAP writer and CDR serializer as MCAP
// files whose clouds carry the time as Ouster, Velodyne, Livox, Hesai and RoboSense write it.
/// Writes a dataset folder as a ROS 2 bag with Foxglove's libraries: `storage` is "mcap-zstd",
/// "mcap-lz4", "mcap-none" or "db3" (their CDR dumped, then Python's sqlite3).
std::string write_ros2_bag(const fs::path& folder, const fs::path& out, const std::string& storage,
                           const std::string& convention, double offset) {
  const std::string writer = std::string(TETHER_NODE) + " " + TETHER_SOURCE_DIR + "/tests/rosbag2/write_rosbag2.js " +
                             folder.string() + " ";
  const std::string options = " --time " + convention + " --stamp-offset " + std::to_string(offset);
  if (storage == "db3") {
    const std::string dump = out.string() + ".jsonl";
    EXPECT_EQ(run(writer + dump + " --format dump" + options), 0);
    EXPECT_EQ(run(std::string("python3 ") + TETHER_SOURCE_DIR + "/tests/rosbag2/make_db3.py " + dump + " " + out.string()), 0);
    return out.string();
  }
  const std::string mcap = out.string() + ".mcap";
  EXPECT_EQ(run(writer + mcap + " --format mcap --compression " + storage.substr(5) + options), 0);
  return mcap;
}

// The three real OS1-128 frames and their real IMU, in every driver's layout: each layout as MCAP
// (zstd) and .db3, and the Ouster one in every MCAP compression.
TEST(Rosbag2RealData, OusterFramesInEveryDriversLayoutAndStorage) {
  std::vector<std::pair<std::string, std::string>> bags = {{"mcap-lz4", "ouster"}, {"mcap-none", "ouster"}};
  for (const std::string convention : {"ouster", "velodyne", "livox", "livox_offset", "hesai", "robosense"}) {
    bags.emplace_back("mcap-zstd", convention);
    bags.emplace_back("db3", convention);
  }
  testing::expect_real_recording_survives("rosbag2", work_dir() / "ouster", testing::ouster_frames_yaml(), bags,
                                          1700000000.0, write_ros2_bag);
}

// Real KITTI scans with a real IMU (a depth camera's layout: x y z and intensity) in every storage.
TEST(Rosbag2RealData, KittiScansWithARealImuInEveryStorage) {
  TETHER_SKIP_WITHOUT_SHARED_DATA(TETHER_KITTI_WITH_IMU_DATA);
  const std::string yaml = testing::kitti_with_real_imu_yaml(work_dir() / "kitti_input");
  testing::expect_real_recording_survives("rosbag2", work_dir() / "kitti", yaml,
                                          {{"mcap-zstd", "none"}, {"mcap-lz4", "none"}, {"mcap-none", "none"}, {"db3", "none"}},
                                          0.0, write_ros2_bag);
}

}  // namespace
}  // namespace tether
