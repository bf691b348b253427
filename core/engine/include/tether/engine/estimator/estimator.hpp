// The tightly coupled sliding-window estimator (paper, "Factor Graph Structure").
//
// State per frame: T_world_imu (pose block), v_world, bias [acc; gyro] (factor_plugin.hpp).
// Factors: preintegrated IMU factors and bias random walks between consecutive frames;
// scan-to-scan registration factors from the newest frame to its N_pre predecessors; a
// scan-to-map registration factor on every frame; factor plugins; and the linear prior that
// marginalization leaves behind. Frames older than the window are marginalized (Schur
// complement), so the cost per frame stays bounded.
//
// Status per frame (a promise about the pose's error, checked against the truth by the bench):
// degraded when the registration Hessian is (nearly) singular or the window's uncertainty of the
// newest position passes on_map_sigma; off the map when the map factor keeps fewer than
// off_map_inlier_fraction of the points; lost when the position uncertainty passes lost_sigma or
// the frame has been off the map for lost_after seconds inside the map's footprint
// (set_map_footprint); else on the map. Lost is latched: a new estimator (re-localization) ends
// it. Without a map (odometry) a frame is never lost. Every output carries the covariance.
//
// Modes (same code, set in YAML): `tight` (the paper), `odometry` (no map factors),
// `decoupled` (scan-to-map registration and IMU prediction only: no scan-to-scan factors and a
// window of two frames, like a filter such as hdl_localization).
//
// Threading: one thread feeds it; Ceres and the backend parallelize internally.
#pragma once

#include <tether/engine/estimator/imu_motion.hpp>
#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/engine/estimator/map_footprint.hpp>
#include <tether/engine/estimator/registration_factor.hpp>
#include <tether/factor_plugin.hpp>
#include <tether/registration.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <memory>
#include <string>
#include <vector>

namespace tether {

/// What the estimator couples (the pipeline's `estimator.mode`).
enum class EstimatorMode {
  kTight,      ///< the paper: scan-to-map, scan-to-scan and IMU factors in one window
  kOdometry,   ///< no map factors: LiDAR-inertial odometry
  kDecoupled,  ///< scan-to-map and IMU prediction only, no window (a loosely coupled baseline)
};

/// "tight", "odometry", "decoupled": the words the pipeline uses.
const char* to_string(EstimatorMode mode);

/// Settings of the estimator (the pipeline's `estimator:` section).
struct EstimatorSettings {
  EstimatorMode mode = EstimatorMode::kTight;
  double window = 5.0;                ///< [s] frames older than this are marginalized
  int scan_to_scan = 3;               ///< N_pre: scan-to-scan factors from the newest frame
  ImuNoiseSettings imu;               ///< IMU noise densities and bias random walks
  double gravity = kStandardGravity;  ///< [m/s^2] magnitude, along -z of the world
  /// Weight and relinearization of registration factors. The weight is 0.3, not 1: a registration
  /// Hessian counts thousands of points as independent, while their errors (voxel discretization,
  /// the map's own) are not, so at full weight a scan outvotes the accelerometer on tilt; where the
  /// scan does not constrain a direction (a corridor's axis) a tilt error of 0.6 mrad then
  /// integrates into 0.006 m/s^2 along it (indoor_hard, 40-60 s: 1.2-1.6 m at 1.0, within 0.09 m at 0.3;
  /// indoor_easy and outdoor_02 unchanged).
  RegistrationFactorSettings registration{0.3};
  int max_iterations = 6;  ///< Levenberg-Marquardt iterations per solve
  // Registration factors are linearized between solves: before each solve every factor whose
  // relative pose moved beyond the relinearization thresholds is re-evaluated, then the solver
  // sees fixed quadratic models (Gauss-Newton on the registration cost, exact IMU factors). A
  // frame gets up to `solve_rounds` solves; a round in which nothing needed relinearizing ends
  // it. With `relinearize_in_solver`, factors re-evaluate inside the solver whenever they move
  // instead (more backend calls, one solve).
  int solve_rounds = 2;
  bool relinearize_in_solver = false;
  // Pre-alignment: before the window is solved, the newest frame is registered alone (the
  // backend's align(), from the IMU prediction) to the map, or to the previous frame when the map
  // does not overlap. The window then starts at the optimum of the newest frame's strongest
  // factor, and its factors are linearized there once instead of once per solver step.
  bool prealign = true;
  int prealign_iterations = 10;           ///< align() iterations
  double prealign_max_rotation = 0.1;     ///< [rad] a larger correction of the prediction is not trusted
  double prealign_max_translation = 0.5;  ///< [m] ... nor a larger shift
  double max_solver_time = 0.1;           ///< [s] per frame
  int num_threads = 2;
  int min_points = 50;                   ///< fewer points after preprocessing: no registration factors
  double off_map_inlier_fraction = 0.3;  ///< map inliers / points below this: tracking off map
  double lost_after = 3.0;               ///< [s] off the map this long inside the map's footprint: lost (0: never)
  // Integrity, from the marginal covariance of the newest pose (FrameOutput::covariance).
  double on_map_sigma = 0.3;  ///< [m] a larger position standard deviation is not `tracking_on_map` (degraded)
  double lost_sigma = 0.7;    ///< [m] a larger one is lost (0: never)
  // ... with an allowance for what the window does not model, grown while the map does not pin
  // both horizontal directions of the position (sliding_window.cpp, allowance()).
  double integrity_acceleration = 0.004;  ///< [m/s^2] unmodelled acceleration error where no registration constrains a direction
  double integrity_drift = 0.02;          ///< odometry drift per distance travelled off the map [m/m]
  double integrity_speed = 2.0;           ///< [m/s] how fast the sensor may have moved during an IMU gap
  double integrity_ratio = 0.01;          ///< weakest / strongest horizontal information below this: a direction is unconstrained
  double degenerate_ratio = 1e-3;         ///< smallest / largest Hessian eigenvalue below this: degraded
  // The reported covariance (FrameOutput::covariance) adds, on every axis, the error the window
  // does not model: registration's own bias (the map model's, and points taken as independent
  // where their errors are not), which its covariance takes for noise that averages out. Measured
  // on the simulated suite: without it the newest pose's rotation was 2-3 sigma off (mean NEES
  // 21 indoors, 30 outdoors); with 0.5 mrad and 5 mm, 4-6, the 99 % bound holding 95-97 %.
  // Integrity (on_map_sigma, lost_sigma) uses the window's covariance without it.
  double unmodelled_rotation_sigma = 0.0005;  ///< [rad]
  double unmodelled_position_sigma = 0.005;   ///< [m]
  double max_imu_gap = 1.0;  ///< [s] longer IMU gaps: no IMU factor, the pose held loosely (and lost, see integrity_speed)
  // Prior on the initial state (when it is given, e.g. init.pose).
  double init_rotation_sigma = 0.01;   ///< [rad]
  double init_position_sigma = 0.05;   ///< [m]
  double init_velocity_sigma = 0.5;    ///< [m/s]
  double init_acc_bias_sigma = 0.2;    ///< [m/s^2]
  double init_gyro_bias_sigma = 0.02;  ///< [rad/s]
};

/// A full state, for initialization.
struct InitialState {
  Isometry3 T_world_imu = Isometry3::Identity();
  Vector3 v_world = Vector3::Zero();
  Vector6 bias = Vector6::Zero();  ///< [acc; gyro]
};

/// Counters for summaries and tests.
struct EstimatorStats {
  std::size_t frames = 0;
  std::size_t marginalized = 0;
  std::size_t window_frames = 0;        ///< frames in the window now
  std::size_t factors = 0;              ///< factors in the window now
  std::size_t backend_evaluations = 0;  ///< registration evaluations, all factors, all frames
  std::size_t skipped_imu = 0;          ///< samples out of order or duplicated
  std::size_t imu_gaps = 0;             ///< frame intervals with an IMU gap
  std::size_t rejected_frames = 0;      ///< frames refused (stamp going backwards, ...)
};

class Estimator {
 public:
  /// `map` may be null (no prior map); `backend` must outlive the estimator.
  Estimator(const EstimatorSettings& settings, const RegistrationBackend& backend, std::shared_ptr<const TargetModel> map);
  ~Estimator();
  Estimator(const Estimator&) = delete;
  Estimator& operator=(const Estimator&) = delete;

  /// The state the first frame starts from (with the configured prior). Until it is set,
  /// frames are reported as initializing.
  void set_initial_state(const InitialState& state);
  bool has_initial_state() const;
  bool initialized() const;

  /// Buffers an IMU sample. Samples out of order or duplicated are skipped (counted); non-finite
  /// ones are refused with a warning.
  void add_imu(const ImuSample& sample);
  /// Passes an auxiliary measurement to the factor plugins.
  void add_measurement(const AuxMeasurement& measurement);
  void add_plugin(std::shared_ptr<FactorPlugin> plugin, std::string name);
  /// Where the map should be seen (see map_footprint.hpp); without it a frame is never lost.
  void set_map_footprint(std::shared_ptr<const MapFootprint> footprint);

  /// Adds a frame: points in the IMU frame, stamp = cloud.stamp. Returns the output for it.
  /// Errors: a stamp not after the previous frame's (the frame is refused; the state is kept).
  Result<FrameOutput> add_frame(std::uint64_t index, const PointCloud& cloud);

  /// Resets `prediction` to cover a sweep over [begin, end] [s] for deskewing: from the newest
  /// frame's state (pose, velocity, biases) and the buffered IMU samples once the estimator has
  /// frames; from the gyro alone (minus the initial gyro bias) before that. Errors as
  /// ImuMotionPrediction::reset (no IMU, stamps outside the buffer).
  Status predict_motion(double begin, double end, ImuMotionPrediction& prediction) const;

  EstimatorStats stats() const;
  const EstimatorSettings& settings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tether
