// A synthetic sweep for the deskew tests and benchmark: a sensor shaking at about 5 rad/s and
// moving at about 2 m/s inside a box room (six planes), points measured at their own times.
#pragma once

#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/lie.hpp>
#include <tether/types.hpp>

#include <cmath>
#include <vector>

namespace tether::test {

/// Analytic T_world_imu(t): ZYX Euler angles and position as sinusoids around a yaw spin, in
/// time since `t0` (so that stamps can be large).
struct ShakeTrajectory {
  double t0 = 1000.0;  ///< [s] absolute time of the trajectory's origin
  Vector3 gravity = Vector3(0.0, 0.0, -kStandardGravity);

  void angles(double t, Vector3& e, Vector3& e_dot) const {
    const double u = t - t0;
    e = Vector3(0.3 * std::sin(9.0 * u + 0.2), 0.2 * std::sin(7.0 * u), 4.0 * u + 0.3 * std::sin(5.0 * u));
    e_dot = Vector3(2.7 * std::cos(9.0 * u + 0.2), 1.4 * std::cos(7.0 * u), 4.0 + 1.5 * std::cos(5.0 * u));
  }
  Matrix3 rotation(double t) const {
    Vector3 e, d;
    angles(t, e, d);
    return (Eigen::AngleAxisd(e.z(), Vector3::UnitZ()) * Eigen::AngleAxisd(e.y(), Vector3::UnitY()) *
            Eigen::AngleAxisd(e.x(), Vector3::UnitX()))
        .toRotationMatrix();
  }
  Vector3 position(double t) const {
    const double u = t - t0;
    return Vector3(1.5 * u + 0.5 * std::sin(3.0 * u), 0.8 * std::sin(2.0 * u), 0.1 * std::sin(6.0 * u));
  }
  Vector3 velocity(double t) const {
    const double u = t - t0;
    return Vector3(1.5 + 1.5 * std::cos(3.0 * u), 1.6 * std::cos(2.0 * u), 0.6 * std::cos(6.0 * u));
  }
  Vector3 acceleration(double t) const {
    const double u = t - t0;
    return Vector3(-4.5 * std::sin(3.0 * u), -3.2 * std::sin(2.0 * u), -3.6 * std::sin(6.0 * u));
  }
  /// Body angular rate of ZYX Euler angles [rad/s].
  Vector3 gyro(double t) const {
    Vector3 e, d;
    angles(t, e, d);
    const double sr = std::sin(e.x()), cr = std::cos(e.x()), sp = std::sin(e.y()), cp = std::cos(e.y());
    return Vector3(d.x() - d.z() * sp, d.y() * cr + d.z() * sr * cp, -d.y() * sr + d.z() * cr * cp);
  }
  Isometry3 pose(double t) const {
    Isometry3 T = Isometry3::Identity();
    T.linear() = rotation(t);
    T.translation() = position(t);
    return T;
  }
  NavState state(double t) const {
    NavState s;
    s.T_world_imu = pose(t);
    s.v_world = velocity(t);
    return s;
  }
  /// IMU samples at `rate` [Hz] over [begin, end], first one at begin + phase.
  std::vector<ImuSample> imu(double begin, double end, double rate, double phase = 0.0) const {
    std::vector<ImuSample> out;
    for (int k = 0;; ++k) {
      const double t = begin + phase + k / rate;
      if (t > end) break;
      ImuSample s;
      s.stamp = t;
      s.gyro = gyro(t);
      s.acc = rotation(t).transpose() * (acceleration(t) - gravity);
      out.push_back(s);
    }
    return out;
  }
};

/// First hit of a ray from inside the box [lo, hi] [m].
inline double box_range(const Vector3& lo, const Vector3& hi, const Vector3& o, const Vector3& d) {
  double best = 1e9;
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 1e-12) best = std::min(best, (hi[a] - o[a]) / d[a]);
    if (d[a] < -1e-12) best = std::min(best, (lo[a] - o[a]) / d[a]);
  }
  return best;
}

/// One sweep: the measured cloud (IMU frame at each point's time, times relative to `stamp`) and
/// where every point is in the world.
struct SyntheticSweep {
  PointCloud cloud;
  std::vector<Vector3> world;  ///< [m] the true surface point of each measurement
};

/// `n` points over [stamp, stamp + period), a MID-360-like quasi-random pattern (elevation -7 to
/// 52 deg), no noise, in a 22 x 16 x 6 m room around the trajectory's start.
inline SyntheticSweep make_sweep(const ShakeTrajectory& trajectory, double stamp, std::size_t n, double period = 0.1) {
  const Vector3 lo(-10.0, -8.0, -1.5), hi(12.0, 8.0, 4.5);
  SyntheticSweep sweep;
  sweep.cloud.stamp = stamp;
  sweep.cloud.points.reserve(n);
  sweep.cloud.times.reserve(n);
  sweep.cloud.intensities.reserve(n);
  sweep.cloud.rings.reserve(n);
  const double s_lo = std::sin(-7.0 * M_PI / 180.0), s_hi = std::sin(52.0 * M_PI / 180.0);
  for (std::size_t i = 0; i < n; ++i) {
    const float t_rel = static_cast<float>(period * static_cast<double>(i) / static_cast<double>(n));
    const double t = stamp + static_cast<double>(t_rel);
    const double az = 2.399963229728653 * static_cast<double>(i);
    const double frac = std::fmod(0.6180339887498949 * static_cast<double>(i) + 0.31, 1.0);
    const double sin_el = s_lo + (s_hi - s_lo) * frac, cos_el = std::sqrt(1.0 - sin_el * sin_el);
    const Vector3 dir(cos_el * std::cos(az), cos_el * std::sin(az), sin_el);
    const Isometry3 T_world_imu = trajectory.pose(t);
    const Vector3 d_world = T_world_imu.linear() * dir;
    const double r = box_range(lo, hi, T_world_imu.translation(), d_world);
    sweep.cloud.points.push_back((r * dir).cast<float>());
    sweep.cloud.times.push_back(t_rel);
    sweep.cloud.intensities.push_back(static_cast<float>(i % 100));
    sweep.cloud.rings.push_back(static_cast<std::uint16_t>(i % 7));
    // The float point, not the double one, is what the sensor reports.
    sweep.world.push_back(T_world_imu * sweep.cloud.points.back().cast<double>());
  }
  return sweep;
}

}  // namespace tether::test
