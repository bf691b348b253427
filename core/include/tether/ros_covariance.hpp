// A pose covariance as ROS messages carry it, for the sinks that publish poses to ROS 1 and ROS 2.
#pragma once

#include <tether/lie.hpp>
#include <tether/types.hpp>

namespace tether {

/// The adjoint of T for tangents [omega; v]: Exp(Ad(T) xi) = T Exp(xi) T^-1.
inline Matrix6 se3_adjoint_of(const Isometry3& T) {
  Matrix6 A = Matrix6::Zero();
  A.topLeftCorner<3, 3>() = T.linear();
  A.bottomRightCorner<3, 3>() = T.linear();
  A.bottomLeftCorner<3, 3>() = skew(Vector3(T.translation())) * T.linear();
  return A;
}

/// FrameOutput::covariance ([omega; v] of the IMU pose, perturbed on the right, in the IMU frame)
/// as geometry_msgs' PoseWithCovariance wants it: of the base pose T_map_base = T_map_imu *
/// T_imu_base, as small rotations and translations in the map's axes, ordered [position; rotation].
inline Matrix6 ros_pose_covariance(const Matrix6& covariance, const Isometry3& T_imu_base, const Isometry3& T_map_base) {
  const Matrix6 to_base = se3_adjoint_of(T_imu_base.inverse());
  Matrix6 to_map = Matrix6::Zero();
  to_map.topLeftCorner<3, 3>() = T_map_base.linear();
  to_map.bottomRightCorner<3, 3>() = T_map_base.linear();
  const Matrix6 J = to_map * to_base;
  const Matrix6 C = J * covariance * J.transpose();
  Matrix6 out;
  out.topLeftCorner<3, 3>() = C.bottomRightCorner<3, 3>();
  out.bottomRightCorner<3, 3>() = C.topLeftCorner<3, 3>();
  out.topRightCorner<3, 3>() = C.bottomLeftCorner<3, 3>();
  out.bottomLeftCorner<3, 3>() = C.topRightCorner<3, 3>();
  return out;
}

}  // namespace tether
