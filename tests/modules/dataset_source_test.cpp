// source/dataset on the real Ouster frames and on synthetic folders.
#include "module_fixture.hpp"

#include "common/test_data.hpp"

#include <tether/io.hpp>
#include <tether/source.hpp>

namespace tether {
namespace {

using test::make_configured;
using test::TempDir;

std::vector<Event> drain(Source& source, Status* end = nullptr) {
  std::vector<Event> events;
  while (true) {
    Event e;
    Status s = source.next(e);
    if (!s) {
      if (end) *end = s;
      break;
    }
    events.push_back(std::move(e));
  }
  return events;
}

TEST(DatasetSource, RealOusterFrames) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("sequences/ouster_os1_128/frame_0.pcd", "sequences/ouster_os1_128/imu.csv");
  const std::string yaml = "path: " + testing::shared_data("sequences/ouster_os1_128") +
                           "\nscans: \"frame_*.pcd\"\nfirst_stamp: 991.58736452\n"
                           "imu_columns: [1, 3, 4, 5, 6, 7, 8]\nimu_stamp_unit: ns\nacc_unit: g\ngyro_unit: deg/s\n";
  auto source = make_configured<Source>("dataset", yaml);
  ASSERT_TRUE(source) << source.status().message();
  EXPECT_EQ((*source)->info().num_scans, std::optional<std::size_t>(3));
  Status end;
  const auto events = drain(**source, &end);
  EXPECT_EQ(end.code(), Status::Code::kEndOfStream);
  std::size_t scans = 0, imu = 0;
  double last = -1e300;
  for (const Event& e : events) {
    EXPECT_GE(stamp_of(e), last) << "events out of order";
    last = stamp_of(e);
    if (auto* s = std::get_if<Scan>(&e)) {
      EXPECT_EQ(s->index, scans);
      EXPECT_DOUBLE_EQ(s->cloud->stamp, 991.58736452 + 0.1 * static_cast<double>(scans));
      EXPECT_TRUE(s->cloud->has_times());
      EXPECT_GT(s->cloud->size(), 100000u);
      ++scans;
    } else if (std::holds_alternative<ImuSample>(e)) {
      ++imu;
    }
  }
  EXPECT_EQ(scans, 3u);
  EXPECT_EQ(imu, 30u);
}

// A small dataset in the documented folder format.
void write_dataset(const TempDir& dir, int scans) {
  std::string stamps, imu = "# stamp,ax,ay,az,gx,gy,gz\n", gt;
  for (int i = 0; i < scans; ++i) {
    PointCloud cloud;
    for (int k = 0; k < 10; ++k) {
      cloud.points.emplace_back(static_cast<float>(i), static_cast<float>(k), 1.0f);
      cloud.times.push_back(0.01f * static_cast<float>(k));
    }
    std::filesystem::create_directories(dir.file("scans"));
    char name[32];
    std::snprintf(name, sizeof(name), "scans/%06d.pcd", i);
    EXPECT_TRUE(write_pcd(dir.file(name), cloud));
    stamps += std::to_string(1.0 + 0.1 * i) + "\n";
    gt += format_tum(1.0 + 0.1 * i, Isometry3::Identity()) + "\n";
  }
  for (int j = 0; j <= scans * 2; ++j) imu += std::to_string(1.0 + 0.05 * j) + ",0,0,9.80665,0,0,0.1\n";
  dir.write("scans/stamps.txt", stamps);
  dir.write("imu.csv", imu);
  dir.write("groundtruth.tum", gt);
  dir.write("dataset.yaml", "description: test\nT_imu_lidar: [0.1, 0.2, 0.3, 0, 0, 0, 1]\n");
}

TEST(DatasetSource, FolderFormatWithTiesInTheDocumentedOrder) {
  TempDir dir;
  write_dataset(dir, 4);
  auto source = make_configured<Source>("dataset", "path: " + dir.path());
  ASSERT_TRUE(source) << source.status().message();
  const SourceInfo info = (*source)->info();
  ASSERT_TRUE(info.T_imu_lidar);
  EXPECT_TRUE(info.T_imu_lidar->translation().isApprox(Vector3(0.1, 0.2, 0.3)));
  const auto events = drain(**source);
  ASSERT_EQ(events.size(), 4u + 9u + 4u);
  // At t = 1.0: IMU, then the scan, then its reference pose.
  EXPECT_TRUE(std::holds_alternative<ImuSample>(events[0]));
  EXPECT_TRUE(std::holds_alternative<Scan>(events[1]));
  EXPECT_TRUE(std::holds_alternative<ReferencePose>(events[2]));
  const Scan& first = std::get<Scan>(events[1]);
  EXPECT_EQ(first.cloud->size(), 10u);
  EXPECT_EQ(first.cloud->times[9], 0.01f * 9.0f);
}

TEST(DatasetSource, BadFoldersAreClearErrors) {
  TempDir dir;
  dir.write("not_a_folder", "x");
  auto file = make_configured<Source>("dataset", "path: " + dir.file("not_a_folder"));
  ASSERT_FALSE(file);
  EXPECT_NE(file.status().message().find("not a folder"), std::string::npos) << file.status().message();

  auto empty = make_configured<Source>("dataset", "path: " + dir.path());
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.status().message().find("/scans: no such folder"), std::string::npos) << empty.status().message();

  TempDir mismatch;
  write_dataset(mismatch, 3);
  mismatch.write("scans/stamps.txt", "1.0\n1.1\n");
  auto stamps = make_configured<Source>("dataset", "path: " + mismatch.path());
  ASSERT_FALSE(stamps);
  EXPECT_NE(stamps.status().message().find("2 stamps for 3 scans"), std::string::npos) << stamps.status().message();

  TempDir bad_imu;
  write_dataset(bad_imu, 2);
  bad_imu.write("imu.csv", "1.0,0,0,9.8,0,0,0\n0.9,0,0,9.8,0,0,0\n");
  auto imu = make_configured<Source>("dataset", "path: " + bad_imu.path());
  ASSERT_FALSE(imu);
  EXPECT_NE(imu.status().message().find(bad_imu.file("imu.csv") + ":2: stamp 0.9 does not increase"), std::string::npos)
      << imu.status().message();
}

TEST(DatasetSource, ABrokenScanEndsTheStreamWithAnErrorNamingTheFile) {
  TempDir dir;
  write_dataset(dir, 3);
  dir.write("scans/000001.pcd", "VERSION 0.7\nFIELDS x y z\n");
  auto source = make_configured<Source>("dataset", "path: " + dir.path());
  ASSERT_TRUE(source) << source.status().message();
  Status end;
  drain(**source, &end);
  EXPECT_EQ(end.code(), Status::Code::kParseError);
  EXPECT_NE(end.message().find("000001.pcd"), std::string::npos) << end.message();
}

TEST(DatasetSource, NonFinitePointsAreDroppedNotFatal) {
  TempDir dir;
  write_dataset(dir, 2);
  PointCloud cloud;
  cloud.points = {{1, 1, 1}, {std::numeric_limits<float>::quiet_NaN(), 0, 0}, {2, 2, 2}};
  ASSERT_TRUE(write_pcd(dir.file("scans/000000.pcd"), cloud));
  auto source = make_configured<Source>("dataset", "path: " + dir.path());
  ASSERT_TRUE(source);
  Status end;
  const auto events = drain(**source, &end);
  EXPECT_EQ(end.code(), Status::Code::kEndOfStream);
  for (const Event& e : events) {
    if (auto* s = std::get_if<Scan>(&e); s && s->index == 0) {
      EXPECT_EQ(s->cloud->size(), 2u);
    }
  }
}

}  // namespace
}  // namespace tether
