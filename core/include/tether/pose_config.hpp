// A pose as every tether file writes it: pipelines (`init.pose`, `extrinsics.T_imu_lidar`),
// dataset.yaml (`T_imu_lidar`), simulator scenarios, module parameters.
#pragma once

#include <tether/config.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <string>
#include <vector>

namespace tether {

/// Reads a pose from a list of numbers, in either of two forms:
///   [x, y, z, qx, qy, qz, qw]      metres; a unit quaternion, w last as in TUM files
///   [x, y, z, roll, pitch, yaw]    metres and radians; R = Rz(yaw) * Ry(pitch) * Rx(roll)
/// Throws ConfigError naming the node when it is not 6 or 7 numbers or when the quaternion's
/// norm is more than 1e-3 from 1 (it is normalized otherwise).
Isometry3 pose_from_config(const Config& node);

/// The same, from numbers already read; `where` is what the error names.
Isometry3 pose_from_numbers(const std::vector<double>& values, const SourceLocation& where);

/// A module's pose parameter, read by its SettingsTable into `values`: `out` gets the pose, or the
/// error names `key`'s place in `params` (kInvalidArgument).
Status pose_parameter(const Config& params, const std::string& key, const std::vector<double>& values, Isometry3& out);

}  // namespace tether
