// A C2-smooth trajectory: uniform cumulative cubic B-splines in R^3 (position) and SO(3)
// (orientation), with analytic velocity, acceleration and body angular rate, so that the IMU can
// be derived exactly from the ground truth.
#pragma once

#include <tether/types.hpp>

#include <Eigen/Geometry>

#include <vector>

namespace tether::sim {

/// Kinematics of the IMU frame at one instant.
struct Kinematics {
  Eigen::Quaterniond q_world_imu = Eigen::Quaterniond::Identity();
  Vector3 p_world = Vector3::Zero();    ///< [m]
  Vector3 v_world = Vector3::Zero();    ///< [m/s]
  Vector3 a_world = Vector3::Zero();    ///< [m/s^2], without gravity
  Vector3 omega_imu = Vector3::Zero();  ///< body angular rate [rad/s], IMU frame
};

/// Uniform cubic B-spline on SE(3) (split R^3 x SO(3)). Control point k belongs to time
/// t0 + (k - 1) dt; the spline is defined on [t0, t0 + (N - 3) dt].
class SplineTrajectory {
 public:
  SplineTrajectory() = default;
  SplineTrajectory(double t0, double dt, std::vector<Vector3> positions, std::vector<Eigen::Quaterniond> rotations);

  double start_time() const { return t0_; }
  double end_time() const { return t0_ + static_cast<double>(num_segments()) * dt_; }
  double knot_dt() const { return dt_; }
  bool empty() const { return positions_.size() < 4; }

  /// Pose of the IMU in the world at `t` (clamped to the valid range).
  Isometry3 pose(double t) const;
  /// Orientation and position only (cheaper than kinematics()).
  void pose(double t, Eigen::Quaterniond& q, Vector3& p) const;
  /// Everything the IMU model needs.
  Kinematics kinematics(double t) const;

 private:
  std::size_t num_segments() const { return positions_.size() < 4 ? 0 : positions_.size() - 3; }
  void locate(double t, std::size_t& segment, double& u) const;

  double t0_ = 0.0;
  double dt_ = 0.1;
  std::vector<Vector3> positions_;
  std::vector<Eigen::Quaterniond> rotations_;
  std::vector<Vector3> deltas_;  ///< Log(R_{k-1}^T R_k), k >= 1 (deltas_[0] unused)
};

/// The spline that passes through `poses` at t0 + i dt (i = 0..N-1), defined on
/// [t0, t0 + (N - 1) dt]: control points solved so that the C2 curve interpolates instead of
/// smoothing, with natural ends. `max_error` receives the largest residual at the knots
/// (position [m], rotation [rad], whichever is the larger number). Needs N >= 2.
SplineTrajectory interpolating_spline(double t0, double dt, const std::vector<Isometry3>& poses, double* max_error = nullptr);

}  // namespace tether::sim
