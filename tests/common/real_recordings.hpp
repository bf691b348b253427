// Real recordings written as bags by other people's code, read back by tether's bag sources: the
// shared part of tests/rosbag's and tests/rosbag2's real-data tests. A real recording (read with
// source/dataset) is written as a dataset folder; a writer (ROS's Python rosbag, Foxglove's
// libraries) makes a bag of it per storage and driver layout; the bag source must give back the
// same points, IMU samples and stamps.
#pragma once

#include "common/test_data.hpp"
#include "modules/module_fixture.hpp"

#include <tether/dataset_writer.hpp>
#include <tether/source.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace tether::testing {

/// Writes the dataset folder `folder` as a bag `out` (without extension) in `storage` with the
/// clouds in `convention`'s layout, every stamp shifted by `offset`; returns the path to read.
using BagWriter = std::function<std::string(const std::filesystem::path& folder, const std::filesystem::path& out,
                                            const std::string& storage, const std::string& convention, double offset)>;

/// Drivers whose layout carries the intensity, and those that carry the ring (tests/rosbag's
/// dataset_to_bag.py and tests/rosbag2's write_rosbag2.js write the same layouts).
inline bool layout_has_intensity(const std::string& convention) {
  return convention != "ouster" && convention != "velodyne";
}
inline bool layout_has_ring(const std::string& convention) { return convention == "hesai" || convention == "robosense"; }

/// For each (storage, convention) of `bags`: the bag `write` makes of the recording that
/// `folder_yaml` reads with source/dataset, read with source `module`, gives its events. Per-point
/// times within 1 us (uint32 ns round to half a nanosecond; float64 epoch seconds hold ~2e-7 s,
/// Livox's float64 epoch nanoseconds ~256 ns); everything else exactly.
inline void expect_real_recording_survives(const std::string& module, const std::filesystem::path& dir,
                                           const std::string& folder_yaml,
                                           const std::vector<std::pair<std::string, std::string>>& bags, double offset,
                                           const BagWriter& write) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  auto real = test::make_configured<Source>("dataset", folder_yaml);
  ASSERT_TRUE(real) << real.status().message();
  DatasetWriter writer;
  ASSERT_TRUE(writer.open((dir / "folder").string(), {}));
  std::vector<Event> expected;
  for (Event e; (*real)->next(e);) {
    ASSERT_TRUE(writer.write(e));
    expected.push_back(e);
  }
  ASSERT_TRUE(writer.close());
  ASSERT_GT(expected.size(), 30u);
  for (const auto& [storage, convention] : bags) {
    SCOPED_TRACE(storage + ", " + convention + " layout");
    const std::string path = write(dir / "folder", dir / (storage + "_" + convention), storage, convention, offset);
    auto source = test::make_configured<Source>(module, "path: " + path + "\n");
    ASSERT_TRUE(source) << source.status().message();
    std::vector<Event> got;
    for (Event e; (*source)->next(e);) got.push_back(e);
    ASSERT_EQ(got.size(), expected.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got[i].index(), expected[i].index()) << "event " << i;
      EXPECT_NEAR(stamp_of(got[i]), stamp_of(expected[i]) + offset, 1e-6) << "event " << i;
      if (const auto* imu = std::get_if<ImuSample>(&expected[i])) {
        // The folder's imu.csv holds the samples in m/s^2 and rad/s as %.17g: exactly these.
        EXPECT_EQ(std::get<ImuSample>(got[i]).acc, imu->acc);
        EXPECT_EQ(std::get<ImuSample>(got[i]).gyro, imu->gyro);
      } else if (const auto* scan = std::get_if<Scan>(&expected[i])) {
        const PointCloud& want = *scan->cloud;
        const PointCloud& have = *std::get<Scan>(got[i]).cloud;
        ASSERT_EQ(have.points, want.points);
        ASSERT_EQ(have.has_times(), want.has_times());
        for (std::size_t k = 0; k < want.times.size(); ++k) ASSERT_NEAR(have.times[k], want.times[k], 1e-6) << "point " << k;
        if (layout_has_intensity(convention) && want.has_intensities()) {
          EXPECT_EQ(have.intensities, want.intensities);
        }
        if (layout_has_ring(convention) && want.has_rings()) {
          EXPECT_EQ(have.rings, want.rings);
        }
      }
    }
  }
  fs::remove_all(dir);
}

/// The folder_yaml of the OS1-128 frames and real IMU of tests/data (Ouster's own decoding, 1 in
/// 10 points, intensity and ring; the accelerometer in g).
inline std::string ouster_frames_yaml() {
  return "path: " + test_data("ouster_os1_128_small") +
         "\nscans: 'frame_*.pcd'\nfirst_stamp: 991.58736452\n"
         "imu_columns: [1, 3, 4, 5, 6, 7, 8]\nimu_stamp_unit: ns\nacc_unit: g\ngyro_unit: deg/s\ngroundtruth: ''\n";
}

/// Six real KITTI scans (.bin: x y z and reflectance, no per-point time) with the first second of
/// the real IMU recording, as a folder in `dir`; returns its folder_yaml. Needs ../shared/data
/// (skip first: TETHER_SKIP_WITHOUT_SHARED_DATA(TETHER_KITTI_WITH_IMU_DATA)).
#define TETHER_KITTI_WITH_IMU_DATA "registration/kitti00/000005.bin", "imu/real_imu_with_trajectory/imu.txt"
inline std::string kitti_with_real_imu_yaml(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  fs::create_directories(dir / "scans");
  for (int i = 0; i <= 5; ++i) {
    const std::string name = "00000" + std::to_string(i) + ".bin";
    fs::copy_file(shared_data("registration/kitti00/" + name), dir / "scans" / name, fs::copy_options::overwrite_existing);
  }
  std::ifstream imu_in(shared_data("imu/real_imu_with_trajectory/imu.txt"));
  std::ofstream imu_out(dir / "imu.csv");
  std::string first_stamp, line;
  for (int k = 0; k < 100 && std::getline(imu_in, line); ++k) {  // 1 s at 100 Hz, as comma separated values
    std::replace(line.begin(), line.end(), ' ', ',');
    if (k == 0) first_stamp = line.substr(0, line.find(','));
    imu_out << line << "\n";
  }
  return "path: " + dir.string() + "\nfirst_stamp: " + first_stamp + "\ngroundtruth: ''\n";
}

}  // namespace tether::testing
