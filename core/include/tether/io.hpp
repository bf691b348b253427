// Readers and writers for the file formats tether meets: point clouds (PCD, PLY, KITTI .bin),
// IMU CSV and trajectories (TUM, KITTI). Every error names the file (and the line for text).
#pragma once

#include <tether/status.hpp>
#include <tether/types.hpp>

#include <string>
#include <vector>

namespace tether {

/// What a point-cloud reader found besides the points.
struct CloudReadReport {
  std::size_t dropped_non_finite = 0;  ///< points with NaN/Inf coordinates, dropped
  std::vector<std::string> fields;     ///< field names in the file, in order
};

/// Reads a point cloud; the format follows the extension: .pcd (ascii, binary,
/// binary_compressed), .ply (ascii, binary little/big endian) or .bin (KITTI: float32 x y z
/// intensity). Fields used: x y z (required), intensity (or scalar_intensity, reflectivity),
/// ring, t / time / timestamp (per-point time, seconds; integer fields are taken as
/// nanoseconds). Points with a non-finite coordinate are dropped and counted in `report`.
Result<PointCloud> read_point_cloud(const std::string& path, CloudReadReport* report = nullptr);

/// Writes x y z (and intensity, t, ring when present) as binary PCD.
Status write_pcd(const std::string& path, const PointCloud& cloud);

/// How an IMU CSV is laid out.
struct ImuCsvFormat {
  std::vector<int> columns = {0, 1, 2, 3, 4, 5, 6};  ///< columns of stamp ax ay az gx gy gz
  double stamp_scale = 1.0;                          ///< multiplies the stamp to seconds (1e-9 for nanoseconds)
  double acc_scale = 1.0;                            ///< multiplies the accelerometer to m/s^2 (9.80665 for g)
  double gyro_scale = 1.0;                           ///< multiplies the gyro to rad/s (pi/180 for deg/s)
};

/// Reads an IMU file: comma- or whitespace-separated, lines starting with '#' and a non-numeric
/// header line are skipped. Stamps must strictly increase; a malformed line or a stamp that does
/// not increase is an error naming the file and line; so is a file without samples.
Result<std::vector<ImuSample>> read_imu_csv(const std::string& path, const ImuCsvFormat& format = {});

/// Reads a TUM trajectory (stamp x y z qx qy qz qw per line, '#' comments). Stamps must strictly
/// increase and the quaternion be of unit length; an empty file is an error.
Result<std::vector<ReferencePose>> read_tum(const std::string& path);
/// Reads a KITTI trajectory (12 numbers per line: the top 3x4 of the pose matrix); stamps are
/// the line numbers unless `stamps` (one per pose) is given.
Result<std::vector<ReferencePose>> read_kitti(const std::string& path, const std::vector<double>* stamps = nullptr);

/// One TUM line for a pose ("stamp x y z qx qy qz qw", full precision, no newline).
std::string format_tum(double stamp, const Isometry3& T);
/// One KITTI line (12 numbers, full precision, no newline).
std::string format_kitti(const Isometry3& T);

}  // namespace tether
