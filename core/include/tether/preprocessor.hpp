// Preprocessor: one stage of the chain that every scan goes through before the estimator.
#pragma once

#include <tether/module.hpp>
#include <tether/types.hpp>

namespace tether {

/// Predicted motion of the IMU frame, offered to preprocessors (deskewing) by the pipeline.
/// Implemented by core from the estimator's latest state and the buffered IMU samples.
class MotionPrediction {
 public:
  virtual ~MotionPrediction() = default;
  /// Pose of the IMU at time `t` relative to the IMU at time `reference` (T_imu(ref)_imu(t)), both
  /// in seconds on the source clock. Returns false when the interval is not covered by the
  /// prediction (no IMU data and beyond the allowed extrapolation).
  virtual bool relative_pose(double reference, double t, Isometry3& T_ref_t) const = 0;
  /// True when the prediction uses a full state estimate (velocity, biases); false when it only
  /// integrates the gyro (before the estimator is initialized).
  virtual bool has_state() const = 0;
};

/// What a preprocessor may know about the scan it processes.
struct PreprocessContext {
  const MotionPrediction* motion = nullptr;  ///< null when no prediction is available
};

/// Transforms a scan in place: crop, downsample, deskew, remove outliers. The cloud is in the IMU
/// frame (the pipeline has applied T_imu_lidar) and keeps its optional channels consistent
/// (PointCloud::consistent()). Returning an error drops the frame with that reason; returning
/// ok with an empty cloud is allowed (the estimator treats it as a blackout).
///
/// Threading: one instance is called from one thread at a time.
class Preprocessor : public Module {
 public:
  virtual Status process(PointCloud& cloud, const PreprocessContext& context) = 0;
  /// True when the stage uses PreprocessContext::motion (deskewing). The pipeline then holds
  /// each scan with per-point times until the IMU covers its sweep, and passes a prediction.
  virtual bool uses_motion() const { return false; }
};

}  // namespace tether
