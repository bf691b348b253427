// FactorPlugin: extra constraints a user adds to the sliding window (a position prior from GNSS,
// planar motion, zero velocity when standing still...). Plugins add Ceres residual blocks on the
// states of the window; core marginalizes them with the rest when their frames leave.
#pragma once

#include <tether/module.hpp>
#include <tether/types.hpp>

#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>
#include <vector>

namespace ceres {
class CostFunction;
class LossFunction;
}  // namespace ceres

namespace tether {

/// The state blocks of one frame, as Ceres parameter blocks (their layout as types, sizes and
/// offsets: tether/factor/pose_block.hpp, in tether::factor_sdk).
///  - pose: 7 doubles [tx ty tz qx qy qz qw] = T_world_imu, quaternion in Eigen's (x y z w)
///    order; its manifold's tangent is [omega; v] acting on the right, as in registration.hpp.
///  - velocity: 3 doubles, the IMU's velocity in the world [m/s].
///  - bias: 6 doubles [acc bias (m/s^2); gyro bias (rad/s)].
enum class StateBlock { kPose, kVelocity, kBias };

/// A state block of a frame in the window.
struct StateRef {
  std::size_t frame = 0;  ///< position in the window, 0 = oldest
  StateBlock block = StateBlock::kPose;
};

/// Read-only view of one frame of the window.
struct WindowFrame {
  std::uint64_t index = 0;                        ///< source frame number
  double stamp = 0.0;                             ///< [s]
  Isometry3 T_world_imu = Isometry3::Identity();  ///< current estimate
  Vector3 v_world = Vector3::Zero();
  Vector6 bias = Vector6::Zero();
};

/// What a plugin sees of the sliding window. Valid only during the call that passes it.
class FactorWindow {
 public:
  virtual ~FactorWindow() = default;
  virtual std::size_t num_frames() const = 0;
  virtual WindowFrame frame(std::size_t i) const = 0;
  /// Adds a residual block over `states` (in the order of the cost function's parameter blocks).
  /// The window takes ownership of `cost` and `loss` (loss may be null) in every case. Returns
  /// false, and adds nothing, when a state is outside the window or the block sizes disagree.
  virtual bool add_residual(ceres::CostFunction* cost, ceres::LossFunction* loss, const std::vector<StateRef>& states) = 0;
};

/// The frame of `window` nearest in time to `stamp` [s] and how far it is from it [s];
/// {num_frames(), infinity} for an empty window. Ties go to the older frame.
inline std::pair<std::size_t, double> nearest_frame(const FactorWindow& window, double stamp) {
  std::pair<std::size_t, double> best{window.num_frames(), std::numeric_limits<double>::infinity()};
  for (std::size_t i = 0; i < window.num_frames(); ++i) {
    const double offset = std::abs(window.frame(i).stamp - stamp);
    if (offset < best.second) best = {i, offset};
  }
  return best;
}

/// Threading: every call comes from the pipeline thread.
class FactorPlugin : public Module {
 public:
  /// An auxiliary measurement from the source (only the kinds the plugin cares about matter).
  virtual void on_measurement(const AuxMeasurement& measurement) { (void)measurement; }
  /// A new frame (the newest, `window.num_frames() - 1`) joined the window: add its factors.
  virtual void on_frame(FactorWindow& window) = 0;
};

}  // namespace tether
