// The sliding window's frames and factors as the window keeps them, and the factors that tie a
// frame's state without registration: the bias random walk, the hold priors across an IMU outage
// and the initial priors. Internal to core/src/estimator (sliding_window.cpp); not installed.
#pragma once

#include <tether/engine/estimator/estimator.hpp>
#include <tether/engine/estimator/imu_factor.hpp>
#include <tether/engine/estimator/marginalization.hpp>
#include <tether/engine/estimator/registration_factor.hpp>
#include <tether/factor/se3_manifold.hpp>
#include <tether/registration.hpp>

#include <memory>
#include <vector>

namespace tether::window {

struct Frame {
  std::uint64_t index = 0;
  double stamp = 0.0;
  double pose[7] = {0, 0, 0, 0, 0, 0, 1};
  double vel[3] = {0, 0, 0};
  double bias[6] = {0, 0, 0, 0, 0, 0};
  std::shared_ptr<const SourceModel> source;  ///< null: no usable points (blackout)
  std::shared_ptr<const TargetModel> target;  ///< built from `source` when a later frame needs it
  std::size_t num_points = 0;

  Isometry3 T() const { return pose_from_block(pose); }
  Vector3 v() const { return Vector3(vel[0], vel[1], vel[2]); }
  Vector6 b() const { return Eigen::Map<const Vector6>(bias); }
};

enum class FactorType { kPrior, kImu, kBias, kMap, kScan, kPlugin };

struct Factor {
  FactorRecord record;
  FactorType type = FactorType::kPrior;
  std::shared_ptr<RegistrationFactor> registration;  ///< for kMap / kScan
  std::shared_ptr<ImuFactor> imu;                    ///< for kImu
  Frame* source_frame = nullptr;                     ///< the newest frame the factor was made for
};

inline BlockRef pose_ref(Frame& f) { return BlockRef{f.pose, 7, BlockKind::kPose}; }
inline BlockRef vel_ref(Frame& f) { return BlockRef{f.vel, 3, BlockKind::kVector}; }
inline BlockRef bias_ref(Frame& f) { return BlockRef{f.bias, 6, BlockKind::kVector}; }

/// The bias random walk between two consecutive frames.
Factor bias_random_walk_factor(const ImuNoiseSettings& noise, Frame& prev, Frame& next);

/// Without an IMU factor the new frame's pose and velocity would float: `next` starts at `prev`
/// moved on at constant velocity, tied to it loosely, so the graph stays well posed through an
/// IMU outage.
std::vector<Factor> hold_priors(Frame& prev, Frame& next);

/// The first frame's priors on pose, velocity and bias, from the settings' initial sigmas.
std::vector<Factor> initial_priors(const EstimatorSettings& settings, Frame& f);

}  // namespace tether::window
