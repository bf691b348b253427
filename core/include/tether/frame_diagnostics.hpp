// What a frame's diagnostics say, the same in every middleware (diagnostic_msgs/DiagnosticStatus
// in ROS 1 and ROS 2): a level from the tracking status, and the key-value pairs a robot's
// supervisor acts on.
#pragma once

#include <tether/types.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace tether {

/// diagnostic_msgs' level: OK (0) on the map, ERROR (2) when lost or without scans, else WARN (1).
inline std::uint8_t diagnostic_level(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kTrackingOnMap: return 0;
    case TrackingStatus::kLost:
    case TrackingStatus::kNoScans: return 2;
    default: return 1;
  }
}

/// The frame's key-value pairs: status, position_sigma_m (the root of the position covariance's
/// trace; "unknown" without a covariance), points, frame_ms (compute), inlier_share (map inliers
/// / points), latency_ms (receipt to output) and dropped_scans (so far).
inline std::vector<std::pair<std::string, std::string>> diagnostic_values(const FrameOutput& frame) {
  const double sigma = std::sqrt(std::max(0.0, frame.covariance.bottomRightCorner<3, 3>().trace()));
  return {{"status", to_string(frame.status)},
          {"position_sigma_m", frame.covariance.isZero(0.0) ? "unknown" : std::to_string(sigma)},
          {"points", std::to_string(frame.num_points)},
          {"frame_ms", std::to_string(frame.timings.total_ms)},
          {"inlier_share", std::to_string(frame.map_inlier_share)},
          {"latency_ms", std::to_string(frame.latency_ms)},
          {"dropped_scans", std::to_string(frame.dropped_scans)}};
}

}  // namespace tether
