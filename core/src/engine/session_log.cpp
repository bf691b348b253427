#include "session_log.hpp"

#include <tether/log.hpp>

#include <algorithm>
#include <cmath>

namespace tether {

void log_hypotheses(const GlobalInitAttempt& a) {
  for (const VerifiedHypothesis& h : a.hypotheses) {
    const Vector3 p = h.T_world_imu.translation();
    const Matrix3 R = h.T_world_imu.linear();
    spdlog::debug(
        "  hypothesis x {:.2f} y {:.2f} z {:.2f} m, yaw {:.1f} deg: score {:.3f}, {:.1f}% inliers, "
        "{:.1f}% on the surface, cost {:.3f} per inlier, pinned {:.1e}",
        p.x(), p.y(), p.z(), std::atan2(R(1, 0), R(0, 0)) * 180.0 / M_PI, h.score, 100.0 * h.inlier_fraction,
        100.0 * h.surface_fraction, h.cost_per_inlier, h.pinned_ratio);
  }
}

void log_global_start(const GlobalInitAttempt& a, std::size_t attempts, const InitialState& state) {
  const Vector3 p = state.T_world_imu.translation();
  const Matrix3 R = state.T_world_imu.linear();  // ZYX Euler angles for the log
  const double deg = 180.0 / M_PI;
  spdlog::info(
      "global initialization at {:.2f} s (attempt {}): x {:.2f} y {:.2f} z {:.2f} m, roll {:.2f} pitch {:.2f} "
      "yaw {:.2f} deg, {:.0f}% inliers; gravity {:.0f} ms, search {:.0f} ms, refinement {:.0f} ms",
      a.stamp, attempts, p.x(), p.y(), p.z(), std::atan2(R(2, 1), R(2, 2)) * deg,
      std::asin(std::clamp(-R(2, 0), -1.0, 1.0)) * deg, std::atan2(R(1, 0), R(0, 0)) * deg,
      100.0 * a.hypotheses.front().inlier_fraction, a.gravity_ms, a.search_ms, a.refine_ms);
  const Vector3 b0 = a.window_bias.acc, b1 = a.bias.acc;
  spdlog::info(
      "  the map's gravity direction is {:.2f} deg from the window's; accelerometer bias [{:.3f} {:.3f} {:.3f}] "
      "-> [{:.3f} {:.3f} {:.3f}] m/s^2",
      a.map_gravity_deg, b0.x(), b0.y(), b0.z(), b1.x(), b1.y(), b1.z());
  if (a.map_gravity_deg > 3.0) {
    spdlog::warn(
        "the map's gravity direction is {:.1f} deg from the IMU's: is the map's z axis up? (the global "
        "localizers and the start assume a gravity-aligned map)",
        a.map_gravity_deg);
  }
}

}  // namespace tether
