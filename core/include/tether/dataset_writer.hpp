// Writes an event stream as a dataset folder, the format that the `dataset` source reads back
// event for event and bit for bit:
//
//   DIR/dataset.yaml      description, T_imu_lidar: [x, y, z, qx, qy, qz, qw] (T_imu_lidar * p_lidar = p_imu)
//   DIR/scans/NNNNNN.pcd  one binary PCD per scan (x y z, t, intensity / ring when present), lidar frame
//   DIR/scans/stamps.txt  one scan stamp per line
//   DIR/imu.csv           '# stamp,ax,ay,az,gx,gy,gz', then one sample per line (IMU frame, m/s^2, rad/s)
//   DIR/groundtruth.tum   T_world_imu at every reference pose: "stamp x y z qx qy qz qw"
//   DIR/map.pcd           the prior map (world frame), binary PCD x y z
//   DIR/scenario.yaml     the scenario that made the data (simulated datasets)
//   DIR/intervals.csv     '# start_s,end_s,label', one challenge interval per line (stamp clock)
//
// Every number in the text files is printed with %.17g, so doubles round-trip exactly. Scans are
// numbered by their order in the stream (from 0), which is their index when read back.
//
// Rotations are written as tum_quaternion(R) and rebuilt by readers with
// Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix() (as read_tum does). A pose round-trips
// bit for bit when its rotation is in the image of that rebuild: tum_canonical() puts it there.
#pragma once

#include <tether/line_file.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace tether {

/// A labelled time interval of a dataset (a challenge, an unmapped stretch).
struct DatasetInterval {
  double start = 0.0;  ///< [s] stamp clock
  double end = 0.0;    ///< [s] stamp clock
  std::string label;   ///< e.g. "shaking", "blackout", "unmapped"; no commas or newlines
};

/// Writes `intervals` as intervals.csv ('# start_s,end_s,label' header).
Status write_intervals_csv(const std::string& path, const std::vector<DatasetInterval>& intervals);
// intervals.csv is read back with tether::read_challenge_intervals (eval.hpp).

/// The quaternion written for R: Quaterniond(R), signed so that its largest component is
/// positive, the three other components rounded to multiples of 2^-44 (~6e-14: far below any
/// sensor's precision) and the largest one recomputed for unit norm. The rounding is what makes
/// the round trip exact: reading R back and converting again lands on the same grid point.
Eigen::Quaterniond tum_quaternion(const Eigen::Matrix3d& R);
/// What readers rebuild from a written quaternion: q.normalized().toRotationMatrix().
Eigen::Matrix3d tum_rotation(const Eigen::Quaterniond& q);
/// T with its rotation replaced by tum_rotation(tum_quaternion(R)) (a change of ~1e-13 rad): a
/// source that emits such poses gets them back bit for bit from a written dataset.
Isometry3 tum_canonical(const Isometry3& T);

/// What dataset.yaml says.
struct DatasetMetadata {
  std::string description;                        ///< one line
  Isometry3 T_imu_lidar = Isometry3::Identity();  ///< extrinsic of the scans
};

/// Streams events into a dataset folder. Not thread-safe; one writer per folder.
///
/// The text files are written line by line with write(2) (tether/line_file.hpp): when the disk
/// fills (or the file-size limit is reached), write() fails naming the file, and the folder holds
/// whole lines and whole scans only, so it reads back up to the last event written (a scan is
/// listed in stamps.txt only once its PCD is complete; a partly written PCD is removed).
class DatasetWriter {
 public:
  DatasetWriter() = default;
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  /// Creates `dir` (if needed) and writes dataset.yaml; replaces scans/, imu.csv and
  /// groundtruth.tum. Leaves map.pcd, scenario.yaml and intervals.csv alone (a simulator may
  /// have put them there already).
  Status open(const std::string& dir, const DatasetMetadata& metadata);

  /// Appends one event. Events must come in nondecreasing stamp order (an error otherwise).
  /// AuxMeasurements have no place in the format: they are skipped and counted.
  Status write(const Event& event);

  /// Writes map.pcd (x y z only).
  Status write_map(const PointCloud& map);
  /// Writes scenario.yaml.
  Status write_scenario(const std::string& yaml_text);
  /// Writes intervals.csv.
  Status write_intervals(const std::vector<DatasetInterval>& intervals);

  /// Flushes and closes the files; the writer can be opened again afterwards.
  Status close();

  const std::string& dir() const { return dir_; }
  std::size_t num_scans() const { return num_scans_; }
  std::size_t num_points() const { return num_points_; }
  std::size_t num_imu() const { return num_imu_; }
  std::size_t num_poses() const { return num_poses_; }
  std::size_t num_skipped() const { return num_skipped_; }

 private:
  std::string dir_;
  bool open_ = false;
  LineFile imu_, gt_, stamps_;
  double last_stamp_ = -1e300;
  std::size_t num_scans_ = 0, num_points_ = 0, num_imu_ = 0, num_poses_ = 0, num_skipped_ = 0;
};

}  // namespace tether
