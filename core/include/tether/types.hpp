// The data that flows through a pipeline: point clouds, IMU samples, reference poses, events.
//
// Conventions used everywhere in tether:
//  - Times are seconds (double) on the source's clock.
//  - A transform is named by its frames and reads right to left: T_a_b * p_b = p_a.
//  - The world (map) frame is z up; gravity points along -z.
//  - Lengths in metres, angles in radians, accelerations in m/s^2, angular rates in rad/s.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <variant>
#include <vector>

namespace tether {

using Vector3 = Eigen::Vector3d;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix3 = Eigen::Matrix3d;
using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Isometry3 = Eigen::Isometry3d;

/// A point cloud as plain arrays (structure of arrays). Optional channels are either empty or
/// exactly as long as `points`.
struct PointCloud {
  double stamp = 0.0;                   ///< reference time of the frame [s]; per-point times are relative to it
  std::vector<Eigen::Vector3f> points;  ///< positions [m] in the cloud's frame (lidar frame from a source)
  std::vector<float> times;             ///< optional: per-point time relative to `stamp` [s]
  std::vector<float> intensities;       ///< optional: intensity or reflectivity [sensor units]
  std::vector<std::uint16_t> rings;     ///< optional: laser ring / beam index

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool has_times() const { return !times.empty(); }
  bool has_intensities() const { return !intensities.empty(); }
  bool has_rings() const { return !rings.empty(); }

  /// Empties every channel and keeps `stamp`.
  void clear();
  /// Reserves every channel that is present.
  void reserve(std::size_t n);
  /// Appends point `i` of `other` (all channels that this cloud carries).
  void push_back_from(const PointCloud& other, std::size_t i);
  /// Copies the metadata (stamp) and which optional channels exist, with no points.
  PointCloud empty_like() const;
  /// True when every optional channel is either empty or as long as `points`.
  bool consistent() const;
};

using PointCloudPtr = std::shared_ptr<PointCloud>;
using PointCloudConstPtr = std::shared_ptr<const PointCloud>;

/// One IMU measurement in the IMU frame.
struct ImuSample {
  double stamp = 0.0;              ///< [s]
  Vector3 acc = Vector3::Zero();   ///< specific force [m/s^2] (about +9.81 on z when level and at rest)
  Vector3 gyro = Vector3::Zero();  ///< angular rate [rad/s]
};

/// A scan as emitted by a source: points in the lidar frame, with per-point time if the sensor has it.
struct Scan {
  std::uint64_t index = 0;  ///< frame number within the source, from 0
  PointCloudPtr cloud;      ///< never null for an emitted scan; may be empty (a blackout)
  /// When a live front end received it (the frame's latency runs from here); unset (the clock's
  /// epoch) for recorded data: the session then takes the time it was handed the scan.
  std::chrono::steady_clock::time_point received{};
  /// Scans the front end dropped, falling behind, since the one it handed on before this.
  std::uint32_t dropped_before = 0;
};

/// A reference pose (ground truth or a reference trajectory) of the IMU frame in the world.
struct ReferencePose {
  double stamp = 0.0;  ///< [s]
  Isometry3 T_world_imu = Isometry3::Identity();
};

/// A measurement for factor plugins (GNSS fix, wheel odometry, a user tag...).
struct AuxMeasurement {
  double stamp = 0.0;          ///< [s]
  std::string kind;            ///< what it is, e.g. "position"; plugins pick the kinds they consume
  Eigen::VectorXd value;       ///< the measurement, units defined by `kind`
  Eigen::MatrixXd covariance;  ///< square, value.size() x value.size(); may be empty (unknown)
};

/// Everything a source can emit, in time order.
using Event = std::variant<ImuSample, Scan, ReferencePose, AuxMeasurement>;

/// Stamp of any event [s].
double stamp_of(const Event& event);

/// The stamp [s] of a time in whole nanoseconds, computed as ROS's Time::toSec() computes it from
/// (sec, nsec): sec + 1e-9 * nsec. A source that emits such stamps gets them back bit for bit
/// from a bag (recorders round to the nearest nanosecond, readers compute this same sum).
double stamp_from_ns(std::int64_t ns);

/// Tracking status reported with every output frame.
enum class TrackingStatus {
  kInitializing = 0,  ///< no pose yet (gravity estimation / global localization running)
  kTrackingOnMap,     ///< map factors constrain the pose
  kTrackingOffMap,    ///< no overlap with the map: range-inertial odometry
  kDegraded,          ///< degenerate geometry or missing points; IMU bridges the gap
  kLost,              ///< the estimate is not trustworthy: off the map where the map has been mapped (estimator.lost_after)
  kNoScans,           ///< no scan for live.scan_timeout seconds of IMU time: the pose is the last frame's, not a new estimate
};

const char* to_string(TrackingStatus status);

/// Per-frame timings [ms].
struct FrameTimings {
  double preprocess_ms = 0.0;  ///< the preprocess chain plus covariance estimation
  double optimize_ms = 0.0;    ///< factor creation, optimization, marginalization
  double total_ms = 0.0;       ///< everything for this frame
  // The estimator's part, split (their sum is the estimator's share of preprocess + optimize).
  double model_ms = 0.0;        ///< registration source model (covariances)
  double prealign_ms = 0.0;     ///< pre-alignment of the newest frame
  double solve_ms = 0.0;        ///< factor creation and the window solve (covariance included)
  double covariance_ms = 0.0;   ///< the newest pose's marginal covariance
  double marginalize_ms = 0.0;  ///< marginalization of the frames that left the window
};

/// What the estimator publishes for every frame, to every sink.
struct FrameOutput {
  std::uint64_t index = 0;                        ///< frame number from the source
  double stamp = 0.0;                             ///< [s]
  Isometry3 T_world_imu = Isometry3::Identity();  ///< pose of the IMU frame in the world (map) frame
  Matrix6 covariance = Matrix6::Zero();  ///< pose covariance in the tangent space [rot; trans] (rad^2, m^2); zero if unknown
  Vector3 v_world = Vector3::Zero();     ///< velocity of the IMU in the world [m/s]
  Vector3 acc_bias = Vector3::Zero();    ///< [m/s^2]
  Vector3 gyro_bias = Vector3::Zero();   ///< [rad/s]
  TrackingStatus status = TrackingStatus::kInitializing;
  FrameTimings timings;
  std::size_t num_points = 0;  ///< points used after preprocessing
  /// Share of the registered points that the scan-to-map factor kept as inliers (0 without a map
  /// factor): below estimator.off_map_inlier_fraction the frame is off the map.
  double map_inlier_share = 0.0;
  /// [ms] from the scan's receipt (Scan::received: by a live front end, else when the session was
  /// handed it) to this output: waiting for the IMU and for the estimator, and the frame's work.
  double latency_ms = 0.0;
  std::uint64_t dropped_scans = 0;  ///< scans dropped before the estimator so far (a front end falling behind)
  /// The frame's scan after preprocessing, in the IMU frame (T_world_imu takes it to the world);
  /// null for a `no_scans` report. Shared, not copied: a sink that keeps it keeps it alive.
  PointCloudConstPtr cloud;
};

}  // namespace tether
