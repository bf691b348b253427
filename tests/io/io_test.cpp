// Readers on real scans (tests/data and the shared data folder), and on broken files.
#include <tether/io.hpp>

#include "common/test_data.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace tether {
namespace {

using testing::shared_data;
using testing::test_data;

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("tether_io_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  void write(const std::string& name, const std::string& content) const {
    std::ofstream(file(name), std::ios::binary) << content;
  }

 private:
  static inline int counter_ = 0;
  fs::path path_;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// First and last points below were read from the files' raw bytes independently of tether.

TEST(ReadPly, SmallGicpPair) {
  auto source = read_point_cloud(test_data("small_gicp_pair/source.ply"));
  ASSERT_TRUE(source) << source.status().message();
  ASSERT_EQ(source->size(), 69792u);
  EXPECT_EQ(source->points.front(), Eigen::Vector3f(0.004045109264552593f, 2.5751945972442627f, -1.5272173881530762f));
  EXPECT_EQ(source->points.back(), Eigen::Vector3f(-0.004093721974641085f, 1.804250717163086f, 0.3399392366409302f));
  ASSERT_TRUE(source->has_intensities());
  EXPECT_EQ(source->intensities.front(), 70.0f);
  EXPECT_FALSE(source->has_times());

  auto target = read_point_cloud(test_data("small_gicp_pair/target.ply"));
  ASSERT_TRUE(target) << target.status().message();
  ASSERT_EQ(target->size(), 69088u);
  EXPECT_EQ(target->points.front(), Eigen::Vector3f(0.0031398916617035866f, 2.570034980773926f, -1.5241568088531494f));
  EXPECT_EQ(target->points.back(), Eigen::Vector3f(-0.004370204173028469f, 1.9261064529418945f, 0.3628981113433838f));
}

TEST(ReadKittiBin, Frames0And5) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("registration/kitti00/000000.bin", "registration/kitti00/000005.bin");
  auto f0 = read_point_cloud(shared_data("registration/kitti00/000000.bin"));
  ASSERT_TRUE(f0) << f0.status().message();
  ASSERT_EQ(f0->size(), 124668u);
  EXPECT_EQ(f0->points.front(), Eigen::Vector3f(52.89794158935547f, 0.02298973873257637f, 1.9979945421218872f));
  EXPECT_EQ(f0->intensities.front(), 0.07999999821186066f);
  EXPECT_EQ(f0->points.back(), Eigen::Vector3f(4.0923752784729f, -1.5071961879730225f, -1.8955610990524292f));
  auto f5 = read_point_cloud(shared_data("registration/kitti00/000005.bin"));
  ASSERT_TRUE(f5);
  ASSERT_EQ(f5->size(), 123924u);
  EXPECT_EQ(f5->points.front(), Eigen::Vector3f(67.97630310058594f, 0.3578560948371887f, 2.5079216957092285f));
  EXPECT_EQ(f5->points.back(), Eigen::Vector3f(3.8533236980438232f, -1.4165985584259033f, -1.776789903640747f));
}

TEST(ReadPcd, OusterFramesWithRingAndTime) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("sequences/ouster_os1_128/frame_0.pcd", "sequences/ouster_os1_128/frame_1.pcd",
                                  "sequences/ouster_os1_128/frame_2.pcd");
  const std::size_t counts[] = {107647, 107357, 107532};
  const float last_t[] = {0.09985139220952988f, 0.09991154819726944f, 0.09997899830341339f};
  for (int k = 0; k < 3; ++k) {
    CloudReadReport report;
    auto cloud = read_point_cloud(shared_data("sequences/ouster_os1_128/frame_" + std::to_string(k) + ".pcd"), &report);
    ASSERT_TRUE(cloud) << cloud.status().message();
    ASSERT_EQ(cloud->size(), counts[k]);
    EXPECT_EQ(report.dropped_non_finite, 0u);
    EXPECT_EQ(report.fields, (std::vector<std::string>{"x", "y", "z", "intensity", "ring", "t"}));
    ASSERT_TRUE(cloud->has_times() && cloud->has_rings() && cloud->has_intensities());
    const auto [lo, hi] = std::minmax_element(cloud->times.begin(), cloud->times.end());
    EXPECT_EQ(*lo, 0.0f);
    EXPECT_EQ(*hi, last_t[k]);
    EXPECT_EQ(cloud->times.back(), last_t[k]);
  }
  auto f0 = read_point_cloud(shared_data("sequences/ouster_os1_128/frame_0.pcd"));
  EXPECT_EQ(f0->points.front(), Eigen::Vector3f(-55.360069274902344f, -4.073940277099609f, 6.594507217407227f));
  EXPECT_EQ(f0->rings.front(), 43);
  EXPECT_EQ(f0->intensities.front(), 13.0f);
  EXPECT_EQ(f0->points.back(), Eigen::Vector3f(-5.401775360107422f, -0.16385935246944427f, -1.953864574432373f));
  EXPECT_EQ(f0->rings.back(), 122);
}

TEST(WritePcd, RoundTripIsBitExact) {
  TempDir dir;
  PointCloud cloud;
  cloud.points = {{1.0f, -2.5f, 3.25f}, {1e-8f, 4e7f, -0.1f}};
  cloud.times = {0.0f, 0.0999f};
  cloud.rings = {3, 65535};
  ASSERT_TRUE(write_pcd(dir.file("a.pcd"), cloud));
  auto back = read_point_cloud(dir.file("a.pcd"));
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(back->points, cloud.points);
  EXPECT_EQ(back->times, cloud.times);
  EXPECT_EQ(back->rings, cloud.rings);
  EXPECT_FALSE(back->has_intensities());
}

TEST(ReadPcd, AsciiAndCompressed) {
  TempDir dir;
  dir.write(
      "a.pcd",
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n");
  auto a = read_point_cloud(dir.file("a.pcd"));
  ASSERT_TRUE(a) << a.status().message();
  ASSERT_EQ(a->size(), 2u);
  EXPECT_EQ(a->points[1], Eigen::Vector3f(4, 5, 6));

  // binary_compressed with a literal-only LZF block: 2 points, columns x x y y z z.
  std::string header =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary_compressed\n";
  const float columns[6] = {1, 4, 2, 5, 3, 6};
  std::string raw(reinterpret_cast<const char*>(columns), sizeof(columns));
  std::string lzf;
  lzf.push_back(static_cast<char>(raw.size() - 1));  // one literal run
  lzf += raw;
  const std::uint32_t sizes[2] = {static_cast<std::uint32_t>(lzf.size()), static_cast<std::uint32_t>(raw.size())};
  dir.write("c.pcd", header + std::string(reinterpret_cast<const char*>(sizes), 8) + lzf);
  auto c = read_point_cloud(dir.file("c.pcd"));
  ASSERT_TRUE(c) << c.status().message();
  ASSERT_EQ(c->size(), 2u);
  EXPECT_EQ(c->points[0], Eigen::Vector3f(1, 2, 3));
  EXPECT_EQ(c->points[1], Eigen::Vector3f(4, 5, 6));
}

void expect_parse_error(const Result<PointCloud>& r, const std::string& file, const std::string& text) {
  ASSERT_FALSE(r);
  EXPECT_NE(r.status().message().find(file), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find(text), std::string::npos) << r.status().message();
}

TEST(ReadPcd, BadInput) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("sequences/ouster_os1_128/frame_0.pcd");
  TempDir dir;
  const std::string real = slurp(shared_data("sequences/ouster_os1_128/frame_0.pcd"));
  dir.write("truncated.pcd", real.substr(0, real.size() / 2));
  expect_parse_error(read_point_cloud(dir.file("truncated.pcd")), dir.file("truncated.pcd"), "truncated");
  dir.write("header_only.pcd", real.substr(0, 120));
  expect_parse_error(read_point_cloud(dir.file("header_only.pcd")), dir.file("header_only.pcd"), "no DATA line");
  dir.write("empty.pcd", "");
  expect_parse_error(read_point_cloud(dir.file("empty.pcd")), dir.file("empty.pcd"), "empty file");
  dir.write("noxyz.pcd",
            "VERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expect_parse_error(read_point_cloud(dir.file("noxyz.pcd")), dir.file("noxyz.pcd"), "no x y z fields (fields: a b c)");
  dir.write("garbage.pcd",
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 two 3\n");
  expect_parse_error(read_point_cloud(dir.file("garbage.pcd")), dir.file("garbage.pcd") + ":10", "not a number: 'two'");
  EXPECT_EQ(read_point_cloud(dir.file("missing.pcd")).status().code(), Status::Code::kNotFound);
  EXPECT_EQ(read_point_cloud(dir.file("x.xyz")).status().code(), Status::Code::kUnsupported);
  dir.write("odd.bin", std::string(18, '\0'));
  expect_parse_error(read_point_cloud(dir.file("odd.bin")), dir.file("odd.bin"), "not a multiple of 16");
}

TEST(ReadPcd, NonFinitePointsAreDroppedAndCounted) {
  TempDir dir;
  PointCloud cloud;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  cloud.points = {{1, 2, 3}, {nan, 0, 0}, {4, 5, 6}, {0, inf, 0}, {0, 0, -inf}};
  cloud.times = {0.0f, 0.01f, 0.02f, 0.03f, 0.04f};
  ASSERT_TRUE(write_pcd(dir.file("nan.pcd"), cloud));
  CloudReadReport report;
  auto back = read_point_cloud(dir.file("nan.pcd"), &report);
  ASSERT_TRUE(back);
  EXPECT_EQ(report.dropped_non_finite, 3u);
  ASSERT_EQ(back->size(), 2u);
  EXPECT_EQ(back->points[1], Eigen::Vector3f(4, 5, 6));
  EXPECT_EQ(back->times[1], 0.02f);  // channels stay aligned with their points
}

TEST(ReadImuCsv, RealOusterImuInGAndDegreesPerSecond) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("sequences/ouster_os1_128/imu.csv");
  ImuCsvFormat format;
  format.columns = {1, 3, 4, 5, 6, 7, 8};
  format.stamp_scale = 1e-9;
  format.acc_scale = 9.80665;
  format.gyro_scale = M_PI / 180.0;
  auto imu = read_imu_csv(shared_data("sequences/ouster_os1_128/imu.csv"), format);
  ASSERT_TRUE(imu) << imu.status().message();
  ASSERT_EQ(imu->size(), 30u);
  EXPECT_DOUBLE_EQ(imu->front().stamp, 991608897160e-9);
  EXPECT_NEAR(imu->front().acc.z(), 1.034912 * 9.80665, 1e-12);
  EXPECT_NEAR(imu->front().gyro.x(), 0.823975 * M_PI / 180.0, 1e-15);
  // Hand-held and moving, but on average the specific force is about one g.
  double mean_norm = 0.0;
  for (const ImuSample& s : *imu) mean_norm += s.acc.norm() / static_cast<double>(imu->size());
  EXPECT_NEAR(mean_norm, 9.81, 1.5);
}

TEST(ReadImuCsv, BadLinesAreNamed) {
  TempDir dir;
  dir.write("bad.csv", "# stamp ax ay az gx gy gz\n0.0,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,zero,0\n");
  auto bad = read_imu_csv(dir.file("bad.csv"));
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.status().message().find(dir.file("bad.csv") + ":3: not a number: 'zero'"), std::string::npos)
      << bad.status().message();

  dir.write("short.csv", "0.0,0,0,9.8,0,0,0\n0.01,0,0,9.8\n");
  auto short_line = read_imu_csv(dir.file("short.csv"));
  ASSERT_FALSE(short_line);
  EXPECT_NE(short_line.status().message().find(":2: expected at least 7 columns, got 4"), std::string::npos);

  dir.write("backwards.csv", "0.0,0,0,9.8,0,0,0\n0.02,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n");
  auto backwards = read_imu_csv(dir.file("backwards.csv"));
  ASSERT_FALSE(backwards);
  EXPECT_NE(backwards.status().message().find(":3: stamp 0.01 does not increase (line 2 has 0.02)"), std::string::npos)
      << backwards.status().message();

  dir.write("duplicate.csv", "0.0,0,0,9.8,0,0,0\n0.0,0,0,9.8,0,0,0\n");
  EXPECT_FALSE(read_imu_csv(dir.file("duplicate.csv")));
  EXPECT_EQ(read_imu_csv(dir.file("none.csv")).status().code(), Status::Code::kNotFound);
}

TEST(ReadTum, RoundTripAndErrors) {
  TempDir dir;
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Vector3(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Vector3(1.5, -2.25, 3.125);
  dir.write("t.tum", "# a comment\n" + format_tum(12.5, T) + "\n");
  auto poses = read_tum(dir.file("t.tum"));
  ASSERT_TRUE(poses) << poses.status().message();
  ASSERT_EQ(poses->size(), 1u);
  EXPECT_DOUBLE_EQ(poses->front().stamp, 12.5);
  EXPECT_TRUE(poses->front().T_world_imu.isApprox(T, 1e-8));
  dir.write("bad.tum", "1 2 3 4 5 6 7\n");
  auto bad = read_tum(dir.file("bad.tum"));
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.status().message().find(":1: expected 8 numbers"), std::string::npos);
}

TEST(ReadKitti, EvoReferenceTrajectory) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("trajectories/evo_kitti00/KITTI_00_gt.txt");
  auto gt = read_kitti(shared_data("trajectories/evo_kitti00/KITTI_00_gt.txt"));
  ASSERT_TRUE(gt) << gt.status().message();
  EXPECT_EQ(gt->size(), 4541u);
  EXPECT_TRUE(gt->front().T_world_imu.isApprox(Isometry3::Identity(), 1e-5));
}

}  // namespace
}  // namespace tether
