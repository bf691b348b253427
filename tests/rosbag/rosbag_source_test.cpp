// source/rosbag on bags that ROS's own Python rosbag wrote from a simulated dataset folder (a
// spinning LiDAR, so that every point has its own time): the same events as the folder, in every
// chunk compression and per-point time convention, and clear errors for what a user gets wrong.
#include "common/real_recordings.hpp"
#include "common/run_command.hpp"
#include "modules/module_fixture.hpp"

#include <tether/dataset_writer.hpp>
#include <tether/source.hpp>

#include <gtest/gtest.h>

#include <fstream>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace tether {
namespace {

using test::make_configured;
namespace fs = std::filesystem;

constexpr double kOffset = 1000.0;  // dataset_to_bag.py's --stamp-offset

fs::path work_dir() { return fs::temp_directory_path() / ("tether_rosbag_test_" + std::to_string(::getpid())); }

int run(const std::string& cmd) { return std::system((cmd + " > /dev/null 2>&1").c_str()); }

class RosbagSource : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::create_directories(work_dir());
    const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
    ASSERT_EQ(run(tether + " sim outdoor_01 --duration 2.0 --threads 1 --no-progress --out " + dataset()), 0);
    const std::string writer =
        std::string("/usr/bin/python3 ") + TETHER_SOURCE_DIR + "/tests/rosbag/dataset_to_bag.py " + dataset();
    for (const std::string c : {"none", "bz2", "lz4"}) ASSERT_EQ(run(writer + " " + bag(c) + " --compression " + c), 0) << c;
    ASSERT_EQ(run(writer + " " + bag("velodyne") + " --time velodyne"), 0);
    ASSERT_EQ(run(writer + " " + bag("two") + " --extra-points-topic"), 0);
    ASSERT_EQ(run(writer + " " + bag("robot") + " --robot-frames"), 0);
    ASSERT_EQ(run(writer + " " + bag("pose") + " --pose-stamped --compression lz4"), 0);
  }
  static void TearDownTestSuite() { fs::remove_all(work_dir()); }

  static std::string dataset() { return (work_dir() / "dataset").string(); }
  static std::string bag(const std::string& name) { return (work_dir() / (name + ".bag")).string(); }

  static std::vector<Event> events(const std::string& module, const std::string& yaml) {
    auto source = make_configured<Source>(module, yaml);
    EXPECT_TRUE(source) << source.status().message();
    std::vector<Event> out;
    if (!source) return out;
    for (;;) {
      Event e;
      const Status s = (*source)->next(e);
      if (s.code() == Status::Code::kEndOfStream) break;
      EXPECT_TRUE(s) << s.message();
      if (!s) break;
      out.push_back(std::move(e));
    }
    return out;
  }

  static void expect_same(const std::vector<Event>& a, const std::vector<Event>& b) {
    for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
      if (a[i].index() != b[i].index() || std::abs(stamp_of(a[i]) + kOffset - stamp_of(b[i])) > 1e-9) {
        ADD_FAILURE() << "event " << i << " differs: kind " << a[i].index() << " at " << stamp_of(a[i]) << " s against kind "
                      << b[i].index() << " at " << stamp_of(b[i]) << " s";
        break;
      }
    }
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].index(), b[i].index()) << "event " << i;
      EXPECT_NEAR(stamp_of(a[i]) + kOffset, stamp_of(b[i]), 1e-9) << "event " << i;
      if (const auto* sa = std::get_if<Scan>(&a[i])) {
        const auto& sb = std::get<Scan>(b[i]);
        EXPECT_EQ(sa->index, sb.index);
        ASSERT_EQ(sa->cloud->size(), sb.cloud->size()) << "scan " << sa->index;
        ASSERT_EQ(sa->cloud->has_times(), sb.cloud->has_times());
        for (std::size_t k = 0; k < sa->cloud->size(); ++k) {
          ASSERT_EQ(sa->cloud->points[k], sb.cloud->points[k]) << "scan " << sa->index << " point " << k;
          if (sa->cloud->has_times()) {
            ASSERT_NEAR(sa->cloud->times[k], sb.cloud->times[k], 1e-9);
          }
        }
      } else if (const auto* ia = std::get_if<ImuSample>(&a[i])) {
        const auto& ib = std::get<ImuSample>(b[i]);
        EXPECT_EQ(ia->acc, ib.acc);
        EXPECT_EQ(ia->gyro, ib.gyro);
      } else if (const auto* ra = std::get_if<ReferencePose>(&a[i])) {
        EXPECT_TRUE(ra->T_world_imu.isApprox(std::get<ReferencePose>(b[i]).T_world_imu, 1e-12));
      }
    }
  }
};

TEST_F(RosbagSource, SameEventsAsTheDatasetFolderInEveryCompression) {
  const std::vector<Event> folder = events("dataset", "path: " + dataset() + "\n");
  ASSERT_GT(folder.size(), 300u);
  for (const std::string c : {"none", "bz2", "lz4"}) {
    SCOPED_TRACE(c);
    expect_same(folder, events("rosbag", "path: " + bag(c) + "\nreference_topic: /reference\n"));
  }
}

TEST_F(RosbagSource, APoseStampedReferenceIsReadAsAnOdometryOne) {
  const std::vector<Event> folder = events("dataset", "path: " + dataset() + "\n");
  expect_same(folder, events("rosbag", "path: " + bag("pose") + "\nreference_topic: /reference\n"));
}

TEST_F(RosbagSource, VelodyneTimeFieldAndNoReference) {
  std::vector<Event> folder = events("dataset", "path: " + dataset() + "\n");
  folder.erase(
      std::remove_if(folder.begin(), folder.end(), [](const Event& e) { return std::holds_alternative<ReferencePose>(e); }),
      folder.end());
  expect_same(folder, events("rosbag", "path: " + bag("velodyne") + "\n"));
  const auto scan = std::find_if(folder.begin(), folder.end(), [](const Event& e) { return std::holds_alternative<Scan>(e); });
  ASSERT_NE(scan, folder.end());
  const std::vector<float>& times = std::get<Scan>(*scan).cloud->times;
  ASSERT_FALSE(times.empty());
  EXPECT_GT(*std::max_element(times.begin(), times.end()) - *std::min_element(times.begin(), times.end()), 0.05f)
      << "a sweep's points should span most of its 0.1 s";
}

TEST_F(RosbagSource, StartAndDurationCutTheBag) {
  const std::vector<Event> cut = events("rosbag", "path: " + bag("none") + "\nstart: 1.0\nduration: 1.0\n");
  ASSERT_FALSE(cut.empty());
  std::size_t scans = 0;
  for (const Event& e : cut) {
    EXPECT_GE(stamp_of(e), kOffset + 1.0 - 0.1);  // scans are recorded 0.05 s after their stamp
    EXPECT_LE(stamp_of(e), kOffset + 2.0 + 1e-9);
    scans += std::holds_alternative<Scan>(e);
  }
  EXPECT_NEAR(static_cast<double>(scans), 10.0, 1.0);
}

TEST_F(RosbagSource, SeveralPointTopicsAreListedAndOneCanBeChosen) {
  auto ambiguous = make_configured<Source>("rosbag", "path: " + bag("two") + "\n");
  ASSERT_FALSE(ambiguous);
  const std::string message = ambiguous.status().message();
  EXPECT_NE(message.find("2 sensor_msgs/PointCloud2 topics; set `points_topic`"), std::string::npos) << message;
  EXPECT_NE(message.find("/points_front"), std::string::npos) << message;
  EXPECT_NE(message.find(bag("two")), std::string::npos) << message;
  auto chosen = make_configured<Source>("rosbag", "path: " + bag("two") + "\npoints_topic: /points_front\n");
  EXPECT_TRUE(chosen) << chosen.status().message();
}

TEST_F(RosbagSource, BadTopicsAndFilesAreClearErrors) {
  auto missing = make_configured<Source>("rosbag", "path: " + bag("none") + "\nimu_topic: /imu/data\n");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.status().message().find("imu_topic '/imu/data' is not in the bag; its topics:\n  /imu (sensor_msgs/Imu)"),
            std::string::npos)
      << missing.status().message();
  auto wrong_type = make_configured<Source>("rosbag", "path: " + bag("none") + "\nreference_topic: /imu\n");
  ASSERT_FALSE(wrong_type);
  EXPECT_NE(wrong_type.status().message().find("'/imu' is sensor_msgs/Imu, not nav_msgs/Odometry or geometry_msgs/PoseStamped"),
            std::string::npos)
      << wrong_type.status().message();
  const std::string not_a_bag = (work_dir() / "not_a_bag.txt").string();  // .csv and .tum are read as IMU and trajectory files
  { std::ofstream(not_a_bag) << "this is not a recording\n"; }
  auto garbage = make_configured<Source>("rosbag", "path: " + not_a_bag + "\n");
  ASSERT_FALSE(garbage);
  EXPECT_NE(garbage.status().message().find(not_a_bag + ": not a ROS 1 bag (no '#ROSBAG V2.0' line at byte 0)"),
            std::string::npos)
      << garbage.status().message();
  auto late = make_configured<Source>("rosbag", "path: " + bag("none") + "\nstart: 100\n");
  ASSERT_FALSE(late);
  EXPECT_NE(late.status().message().find("is after the bag's end"), std::string::npos) << late.status().message();
}

TEST_F(RosbagSource, InspectDescribesTheTopicsAndPrintsASourceBlockThatReadsTheBag) {
  const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
  const testing::CommandResult inspected = testing::run_command(tether + " inspect " + bag("two"));
  EXPECT_EQ(inspected.exit_code, 0) << inspected.out;
  const std::string& two = inspected.out;
  for (const char* expected :
       {"ROS 1 bag v2.0", "read by source/rosbag", "2.000 s of data", "/imu", "sensor_msgs/Imu", "401  200.00 Hz",
        "/points_front", "fields x(float32) y(float32) z(float32) t(uint32)",
        "per-point time: t, uint32 nanoseconds relative to the header stamp; 0.0 .. 100.0 ms", "/reference", "nav_msgs/Odometry",
        "several PointCloud2 topics (/points, /points_front): points_topic chooses one", "  source:\n    module: rosbag\n",
        "    points_topic: /points\n    reference_topic: /reference\n"}) {
    EXPECT_NE(two.find(expected), std::string::npos) << "no '" << expected << "' in:\n" << two;
  }
  // The printed block reads the bag: its source gives the events of the folder.
  const std::size_t block = two.find("  source:\n");
  ASSERT_NE(block, std::string::npos);
  std::string yaml;
  for (std::size_t line = two.find('\n', block) + 1; line < two.size();) {
    const std::size_t end = two.find('\n', line);
    yaml += two.substr(line + 4, end - line - 4) + "\n";  // "    key: value" below "  source:"
    line = end + 1;
  }
  expect_same(events("dataset", "path: " + dataset() + "\n"), events("rosbag", yaml));

  const testing::CommandResult velodyne = testing::run_command(tether + " inspect " + bag("velodyne"));
  EXPECT_EQ(velodyne.exit_code, 0) << velodyne.out;
  EXPECT_NE(velodyne.out.find("per-point time: time, float32 seconds relative to the header stamp"), std::string::npos)
      << velodyne.out;

  const std::string not_a_bag = (work_dir() / "not_a_bag.txt").string();  // .csv and .tum are read as IMU and trajectory files
  { std::ofstream(not_a_bag) << "this is not a recording\n"; }
  const testing::CommandResult garbage = testing::run_command(tether + " inspect " + not_a_bag);
  EXPECT_EQ(garbage.exit_code, 2);
  EXPECT_NE(garbage.out.find(not_a_bag + ": not a recording that a source module reads (asked: "), std::string::npos)
      << garbage.out;
}

TEST_F(RosbagSource, ARobotsFramesGiveTheExtrinsicAndTheReference) {
  // /tf_static: base_link -> imu and base_link -> lidar; the reference as /tf (map -> base_link)
  // and as Odometry poses of base_link: all of it is carried to the IMU's frame.
  auto folder = make_configured<Source>("dataset", "path: " + dataset() + "\n");
  ASSERT_TRUE(folder) << folder.status().message();
  const Isometry3 T_imu_lidar = *(*folder)->info().T_imu_lidar;
  std::vector<ReferencePose> expected;
  for (const Event& e : events("dataset", "path: " + dataset() + "\n"))
    if (const auto* r = std::get_if<ReferencePose>(&e)) expected.push_back(*r);
  ASSERT_GT(expected.size(), 10u);
  for (const std::string reference : {"reference_topic: /tf\nreference_frame: base_link\n", "reference_topic: /reference\n"}) {
    SCOPED_TRACE(reference);
    const std::string yaml = "path: " + bag("robot") + "\n" + reference;
    auto source = make_configured<Source>("rosbag", yaml);
    ASSERT_TRUE(source) << source.status().message();
    ASSERT_TRUE((*source)->info().T_imu_lidar);
    EXPECT_TRUE((*source)->info().T_imu_lidar->isApprox(T_imu_lidar, 1e-12));
    std::vector<ReferencePose> got;
    for (const Event& e : events("rosbag", yaml))
      if (const auto* r = std::get_if<ReferencePose>(&e)) got.push_back(*r);
    ASSERT_EQ(got.size(), expected.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_NEAR(got[i].stamp, expected[i].stamp + kOffset, 1e-9);
      EXPECT_LT((got[i].T_world_imu.translation() - expected[i].T_world_imu.translation()).norm(), 1e-9) << "pose " << i;
      EXPECT_TRUE(got[i].T_world_imu.linear().isApprox(expected[i].T_world_imu.linear(), 1e-9)) << "pose " << i;
    }
  }
  auto unnamed = make_configured<Source>("rosbag", "path: " + bag("robot") + "\nreference_topic: /tf\n");
  ASSERT_FALSE(unnamed);
  EXPECT_NE(unnamed.status().message().find(
                "reference_topic /tf is a tf2_msgs/TFMessage: reference_frame must name the child frame whose pose it is"),
            std::string::npos)
      << unnamed.status().message();
}

/// Writes a dataset folder as a ROS 1 bag with ROS's Python rosbag: `storage` is the chunk
/// compression (none, bz2, lz4).
std::string write_ros1_bag(const fs::path& folder, const fs::path& out, const std::string& storage,
                           const std::string& convention, double offset) {
  const std::string bag = out.string() + ".bag";
  EXPECT_EQ(run(std::string("/usr/bin/python3 ") + TETHER_SOURCE_DIR + "/tests/rosbag/dataset_to_bag.py " + folder.string() +
                " " + bag + " --compression " + storage + " --time " + convention + " --stamp-offset " + std::to_string(offset)),
            0);
  return bag;
}

// Real data in every driver's layout: the OS1-128 frames and IMU of tests/data as bags whose clouds
// carry the time as Ouster, Velodyne, Livox (absolute float64 ns, or uint32 offsets), Hesai and
// RoboSense (absolute float64 s) write it, on an epoch-like clock; the Ouster layout in every
// chunk compression.
TEST(RosbagRealData, OusterFramesInEveryDriversLayout) {
  std::vector<std::pair<std::string, std::string>> bags = {{"bz2", "ouster"}, {"lz4", "ouster"}};
  for (const std::string convention : {"ouster", "velodyne", "livox", "livox_offset", "hesai", "robosense"})
    bags.emplace_back("none", convention);
  testing::expect_real_recording_survives("rosbag", work_dir() / "real", testing::ouster_frames_yaml(), bags, 1700000000.0,
                                          write_ros1_bag);
}

// Real KITTI scans (no per-point time: x y z and intensity, a depth camera's layout) with a real IMU, in every chunk
// compression.
TEST(RosbagRealData, KittiScansWithARealImuInEveryCompression) {
  TETHER_SKIP_WITHOUT_SHARED_DATA(TETHER_KITTI_WITH_IMU_DATA);
  const std::string yaml = testing::kitti_with_real_imu_yaml(work_dir() / "kitti_input");
  testing::expect_real_recording_survives("rosbag", work_dir() / "kitti", yaml, {{"none", "none"}, {"bz2", "none"}, {"lz4", "none"}},
                                          0.0, write_ros1_bag);
}

}  // namespace
}  // namespace tether
