// The layout of the state blocks that a factor plugin's cost functions take (StateBlock in
// factor_plugin.hpp), as types: sizes, offsets and the conversions, so that a cost function
// says PoseBlock::kSize where it would otherwise say 7. Part of tether::factor_sdk.
//  - pose: [tx ty tz qx qy qz qw] = T_world_imu, the quaternion in Eigen's (x y z w) order; its
//    tangent is [omega; v] acting on the right (se3_manifold.hpp).
//  - velocity: the IMU's velocity in the world [m/s].
//  - bias: [accelerometer bias (m/s^2); gyro bias (rad/s)].
// Threading: constants and pure functions.
#pragma once

#include <tether/factor_plugin.hpp>
#include <tether/types.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace tether {

/// The pose block of a frame.
struct PoseBlock {
  static constexpr int kSize = 7;         ///< doubles in the parameter block
  static constexpr int kTangentSize = 6;  ///< [omega; v]
  static constexpr int kTranslation = 0;  ///< offset of [tx ty tz] [m]
  static constexpr int kRotation = 3;     ///< offset of [qx qy qz qw], unit norm
};

/// The velocity block of a frame: v_world [m/s].
struct VelocityBlock {
  static constexpr int kSize = 3;
};

/// The bias block of a frame.
struct BiasBlock {
  static constexpr int kSize = 6;
  static constexpr int kAccelerometer = 0;  ///< offset of the accelerometer bias [m/s^2]
  static constexpr int kGyro = 3;           ///< offset of the gyro bias [rad/s]
};

/// Doubles in the parameter block of `block` (what a cost function's parameter_block_sizes()
/// must say for it).
constexpr int block_size(StateBlock block) {
  return block == StateBlock::kPose ? PoseBlock::kSize : block == StateBlock::kVelocity ? VelocityBlock::kSize : BiasBlock::kSize;
}

/// Dimension of the tangent space of `block` (6 for a pose, else its size).
constexpr int tangent_size(StateBlock block) { return block == StateBlock::kPose ? PoseBlock::kTangentSize : block_size(block); }

/// The translation of a pose block [m], for cost functions templated on the scalar (autodiff).
template <typename T>
Eigen::Map<const Eigen::Matrix<T, 3, 1>> pose_translation(const T* pose) {
  return Eigen::Map<const Eigen::Matrix<T, 3, 1>>(pose + PoseBlock::kTranslation);
}

/// The rotation of a pose block (R_world_imu), as above.
template <typename T>
Eigen::Map<const Eigen::Quaternion<T>> pose_rotation(const T* pose) {
  return Eigen::Map<const Eigen::Quaternion<T>>(pose + PoseBlock::kRotation);
}

/// Reads a pose block into an isometry (the quaternion is normalized).
inline Isometry3 pose_from_block(const double* x) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = pose_rotation(x).normalized().toRotationMatrix();
  T.translation() = pose_translation(x);
  return T;
}

/// Writes an isometry into a pose block.
inline void pose_to_block(const Isometry3& T, double* x) {
  Eigen::Map<Vector3>{x + PoseBlock::kTranslation} = T.translation();
  Eigen::Map<Eigen::Quaterniond>{x + PoseBlock::kRotation} = Eigen::Quaterniond(T.linear()).normalized();
}

}  // namespace tether
