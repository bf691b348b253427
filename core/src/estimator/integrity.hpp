// Integrity of the sliding window's newest frame: a status is a promise about the pose's error.
//
// With a map, the frame is lost (and stays lost until a restart: re-localization builds a new
// estimator) when the window's own uncertainty of its position, grown by the error its models do
// not hold (the allowance), passes lost_sigma, or when it has been off the map for lost_after
// seconds inside the map's footprint, where the sensor should see the map (the estimate has left
// it, not the sensor). It is on the map only while that uncertainty stays within on_map_sigma:
// the map factor fits along a corridor wherever the estimate slides, so its inliers alone cannot
// say it. Without a map (odometry) the registration's own status stands.
//
// The allowance is the error the window's covariance does not model, grown since the map last
// pinned both horizontal directions of the position:
//  - where no registration factor constrains a horizontal direction (a corridor's axis, a wall
//    faced), only the IMU carries it, and a small tilt or bias error integrates twice:
//    0.5 a t^2 with a = integrity_acceleration;
//  - off the map with scan-to-scan registration, odometry drift: integrity_drift of the distance;
//  - a gap in the IMU (and scans): the sensor may have been carried integrity_speed x gap away.
//
// Internal to core/src/estimator (sliding_window.cpp); not installed.
#pragma once

#include <tether/engine/estimator/estimator.hpp>
#include <tether/engine/estimator/map_footprint.hpp>

#include <limits>
#include <memory>
#include <optional>

namespace tether {

/// What the integrity check reads of one frame of the window.
struct IntegrityFrame {
  std::uint64_t index = 0;
  double stamp = 0.0;
  Isometry3 T_world_imu = Isometry3::Identity();
};

/// What the newest frame's registration factors kept, in its tangent [omega; v].
struct RegistrationInformation {
  Matrix6 map = Matrix6::Zero();    ///< the scan-to-map factor
  Matrix6 scans = Matrix6::Zero();  ///< the scan-to-scan factors
};

class IntegrityMonitor {
 public:
  explicit IntegrityMonitor(const EstimatorSettings& settings) : settings_(settings) {}

  void set_map_footprint(std::shared_ptr<const MapFootprint> footprint) { footprint_ = std::move(footprint); }

  /// The newest frame's status: `status` (from its registration factors) checked against the
  /// window's covariance `covariance` of the newest pose (null: unknown), what registration kept
  /// `information`, the frame before it (null: none) and the IMU gap before it `gap` [s] (0: none).
  TrackingStatus check(TrackingStatus status, const IntegrityFrame& newest, const IntegrityFrame* previous,
                       const RegistrationInformation& information, const std::optional<Matrix6>& covariance, double gap);

  bool lost() const { return lost_; }

  /// Whether `information` (a tangent [omega; v] information of a frame with rotation `R_world_imu`)
  /// constrains both horizontal directions of its position in the world.
  static bool pins_horizontal(const Matrix6& information, const Matrix3& R_world_imu, double ratio);

  /// The largest standard deviation [m] of a pose covariance's position (infinite when unknown).
  static double position_sigma(const std::optional<Matrix6>& covariance);

 private:
  double allowance(const IntegrityFrame& newest, const IntegrityFrame* previous, const RegistrationInformation& information,
                   bool map_pins, double gap);

  const EstimatorSettings& settings_;
  std::shared_ptr<const MapFootprint> footprint_;
  bool lost_ = false;
  double off_map_since_ = std::numeric_limits<double>::quiet_NaN();  ///< [s] first frame of the current off-map
                                                                      ///< stretch inside the footprint
  double dead_reckoning_ = 0.0;  ///< [s] time no registration constrained a horizontal direction
  double odometry_ = 0.0;        ///< [m] distance travelled without the map pinning the position
  double gap_ = 0.0;             ///< [m] how far the sensor may have gone during sensing gaps
};

}  // namespace tether
