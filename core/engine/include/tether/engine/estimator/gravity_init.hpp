// Gravity direction and IMU-state estimation at start-up (paper, "Gravity Direction Estimation",
// Eqs. 10-12), for global localization with no prior pose.
//
// Method:
//  1. LiDAR-only odometry over the window: every frame is deskewed (per-point times, rotation from
//     the gyro, translation from the odometry's last velocity), then registered scan-to-model
//     against an incrementally built target (the backend's IncrementalTarget, fed with the last
//     `target_frames` registered frames) from a constant-velocity prediction (rotation from the
//     gyro when it covers the frame interval).
//  2. A batch Levenberg-Marquardt problem (Eq. 10) over the frames of the last `window` seconds:
//     relative-pose factors between consecutive frames from that odometry (fixed sigmas),
//     preintegrated IMU factors between consecutive frames, states pose / velocity per frame and
//     one bias for the window (2 s of random walk is far below what the data resolves), a weak
//     zero prior on the bias. The gauge (position and yaw of the first frame) is fixed by a strong
//     prior; roll and pitch of the first frame stay free and start from the mean acceleration
//     rotated into the first frame, aligned with +z by Eq. (11) (the antiparallel case, a sensor
//     upside down, is handled). The problem is solved twice, the second time with the IMU
//     re-integrated at the first solution's bias. When the relative-pose residuals stay large the
//     odometry and the IMU disagree (the registration slipped) and no state is returned.
//
// What 2 s can resolve: the horizontal accelerometer bias is not separable from tilt without
// rotation about a horizontal axis (under a turn about the vertical, both are constant in the
// IMU frame); the zero prior keeps it near 0, so |b_a horizontal| / g goes into the gravity
// direction (0.05 m/s^2 is 0.3 deg). On top of that the IMU's and the odometry's noise leave
// about 0.2 deg rms over 2 s with a 0.02 m/s^2/sqrt(Hz) accelerometer (test
// GravityInitSimNoise). The gyro bias is resolved down to the gyro's angle random walk over the window. Give
// the IMU noise densities of the real sensor (estimator.imu). When the attitude is known from
// elsewhere (the global start registers the window against a gravity-aligned map),
// estimate_given_gravity() resolves the bias instead.
//
// Frames: clouds are in the IMU frame (T_imu_lidar applied, as the estimator takes them). The
// output world frame W is gravity-aligned (z up, gravity along -z), with its origin at the IMU
// position of the last frame and its x axis along the last frame's heading (yaw 0 in ZYX Euler
// angles): T_world_imu of the last frame carries roll and pitch only. This is the frame
// GlobalLocalizer::localize() wants its scan in.
//
// Accelerometer units: the window's mean |acc| decides between m/s^2 and g (see
// detect_accelerometer_scale) unless the scale is set; the result says which scale was used, and
// every later sample must be multiplied by it before it goes to the estimator.
//
// Threading: not thread-safe; one thread feeds it. The backend and Ceres parallelize internally.
// Ownership: the backend is borrowed and must outlive the initializer.
#pragma once

#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/registration.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <memory>
#include <string>
#include <vector>

namespace tether {

/// The scale that turns raw accelerometer values into m/s^2: 1 when the mean |acc| of `samples`
/// is within `tolerance` (relative) of `gravity`, `gravity` when it is within `tolerance` of 1
/// (the sensor reports g). Motion and tilt do not matter (norms are averaged), orientation
/// neither (upside down works). Errors: kInsufficientData with no sample; kInvalidArgument when
/// the mean fits neither unit (the message gives the mean) or a value is not finite.
Result<double> detect_accelerometer_scale(const std::vector<ImuSample>& samples, double gravity = kStandardGravity,
                                          double tolerance = 0.3);

/// The rotation of Eq. (11): R * mu = g_w for unit vectors mu (mean specific force, IMU frame)
/// and g_w (world up). Also when mu = -g_w (a rotation by pi about an axis normal to g_w).
Matrix3 rotation_aligning(const Vector3& mu, const Vector3& g_w = Vector3::UnitZ());

/// Settings of the gravity initializer (a part of the pipeline's `init:` section).
struct GravityInitSettings {
  double window = 2.0;                       ///< [s] span of frames used by the batch problem
  int min_frames = 5;                        ///< fewer frames in the window: not ready
  int min_points = 100;                      ///< fewer points in a frame: the odometry restarts after it
  double min_inlier_fraction = 0.3;          ///< registration inliers / points below this: the odometry restarts
  double max_imu_gap = 0.05;                 ///< [s] a longer stretch without IMU samples in the window fails estimate()
  double acc_scale = 0.0;                    ///< multiply raw accelerometer values by this; 0 = detect (1 or gravity)
  double gravity = kStandardGravity;         ///< [m/s^2] magnitude, along -z of the world
  ImuNoiseSettings imu;                      ///< noise densities for the IMU factors (random walks unused)
  int target_frames = 20;                    ///< registered frames kept in the odometry's target
  bool deskew = true;                        ///< undo the motion within a frame when the cloud has per-point times
  AlignSettings align;                       ///< registration against the odometry target
  double relative_rotation_sigma = 0.003;    ///< [rad] relative-pose factor, rotation (odometry noise per frame pair)
  double relative_translation_sigma = 0.01;  ///< [m] relative-pose factor, translation
  double gauge_sigma = 1e-3;                 ///< [m, rad] the strong prior on position and yaw of the first frame
  double acc_bias_sigma = 0.2;               ///< [m/s^2] zero-mean prior on the accelerometer bias
  double gyro_bias_sigma = 0.02;             ///< [rad/s] zero-mean prior on the gyro bias
  double max_relative_pose_rms =
      0.6;  ///< whitened RMS of the relative-pose residuals above this: the odometry and the IMU disagree, estimate() fails
  double degenerate_ratio =
      1e-3;  ///< smallest / largest eigenvalue of a registration Hessian block below this: the frame counts as degenerate
  int max_iterations = 50;  ///< Levenberg-Marquardt iterations per solve (two solves)
  int num_threads = 2;      ///< Ceres threads
};

/// What estimate() found: the state of the last frame in the gravity-aligned frame W (header comment).
struct GravityInitResult {
  double stamp = 0.0;                             ///< [s] of the last frame
  Isometry3 T_world_imu = Isometry3::Identity();  ///< roll and pitch from gravity, yaw 0, position 0
  Vector3 v_world = Vector3::Zero();              ///< [m/s] IMU velocity in W
  ImuBias bias;                                   ///< [m/s^2, rad/s], in the scaled units (m/s^2)
  Vector3 gravity_imu = Vector3::Zero();          ///< unit gravity direction (down) in the last frame's IMU frame
  double acc_scale = 1.0;                         ///< what raw accelerometer values were (and must be) multiplied by
  std::vector<ReferencePose> trajectory;          ///< every window frame's T_world_imu in W, oldest first (last = T_world_imu)
  std::vector<ReferencePose> odometry;            ///< the LiDAR-only odometry of the same frames (T_odom_imu, arbitrary frame)
  // Diagnostics.
  std::size_t frames = 0;                   ///< frames in the batch problem
  int iterations = 0;                       ///< Levenberg-Marquardt iterations, both solves
  double gravity_correction_deg = 0.0;      ///< [deg] between Eq. (11)'s guess and the estimate (motion's effect)
  double imu_residual_rms = 0.0;            ///< whitened RMS of the IMU residuals (about 1 when consistent)
  double relative_pose_residual_rms = 0.0;  ///< whitened RMS of the relative-pose residuals
  double max_imu_gap = 0.0;                 ///< [s] longest stretch without an IMU sample in the window
  std::size_t degenerate_frames = 0;  ///< window frames whose registration was degenerate (a corridor): velocity along it is weak
  double odometry_ms = 0.0;           ///< [ms] registration of the window's frames, summed
  double optimization_ms = 0.0;       ///< [ms] the batch problem
};

class GravityInitializer {
 public:
  /// `backend` must outlive the initializer. Settings are taken as given (the pipeline validates them).
  GravityInitializer(const GravityInitSettings& settings, const RegistrationBackend& backend);
  ~GravityInitializer();
  GravityInitializer(const GravityInitializer&) = delete;
  GravityInitializer& operator=(const GravityInitializer&) = delete;

  /// Buffers a raw IMU sample (units as the sensor gives them). Samples not after the previous
  /// one, or not finite, are skipped and counted.
  void add_imu(const ImuSample& sample);

  /// Adds a frame: points in the IMU frame (preprocessed), stamp = cloud.stamp, optional per-point
  /// times for deskewing. The frame is registered as soon as the IMU covers it (here or in a later
  /// call). Errors: a stamp not after the previous frame's (kInvalidArgument; the frame is
  /// refused, the window kept); fewer than min_points points (kInsufficientData; the window is
  /// emptied, the frame dropped); a registration that fails or keeps too few inliers (the window
  /// restarts from that frame). After a restart ready() is false until a new window is covered.
  Status add_frame(const PointCloud& cloud);

  /// True when the frames span `window` seconds (at least min_frames of them) and the IMU reaches
  /// the last one. estimate() may still fail (an IMU gap, units that fit nothing).
  bool ready() const;
  /// Why ready() is false, as estimate() would say it (empty when ready).
  std::string not_ready_reason() const;

  /// Runs the batch problem on the current window. Does not consume the window: frames may be
  /// added and estimate() called again (the window slides). Errors: kInsufficientData (not
  /// ready: the message says what is missing; an IMU gap longer than max_imu_gap; no IMU),
  /// kInvalidArgument (accelerometer units), kDegenerate (the odometry and the IMU disagree: the
  /// relative-pose residuals exceed max_relative_pose_rms, as when the registration slipped;
  /// no state is returned then), kInternal (the solver failed).
  Result<GravityInitResult> estimate();

  /// estimate() with the last frame's gravity direction known: `gravity_imu` (down, in the last
  /// frame's IMU frame; normalized here) held by a prior of `sigma` [rad] per tilt axis, as when
  /// the window's scan was registered against a gravity-aligned map. What the window alone cannot
  /// separate, the horizontal accelerometer bias from tilt (top), is then resolved: velocity and
  /// biases come out consistent with that attitude. Same window and errors as estimate(), and
  /// kInvalidArgument for a direction that is not finite or zero, or a sigma that is not > 0.
  Result<GravityInitResult> estimate_given_gravity(const Vector3& gravity_imu, double sigma);

  /// Forgets frames and IMU samples.
  void reset();

  std::size_t num_frames() const;         ///< frames in the window (registered or waiting for IMU)
  std::size_t skipped_imu() const;        ///< samples refused by add_imu
  std::size_t odometry_restarts() const;  ///< how often add_frame restarted the odometry
  const GravityInitSettings& settings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tether
