// Synthetic IMU for the estimator tests: a smooth trajectory with analytic pose, velocity,
// specific force and angular rate, and plain world-frame integration of Eqs. (4)-(6).
#pragma once

#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/lie.hpp>
#include <tether/types.hpp>

#include <cmath>
#include <random>
#include <vector>

namespace tether::test {

/// Rotation Rz(yaw) Ry(pitch) Rx(roll) and position from sinusoids; everything analytic.
struct SinusoidTrajectory {
  Vector3 gravity = Vector3(0.0, 0.0, -kStandardGravity);

  // Euler angles and their rates.
  void angles(double t, Vector3& e, Vector3& e_dot) const {
    e = Vector3(0.4 * std::sin(1.3 * t + 0.5), 0.3 * std::sin(1.1 * t), 0.5 * std::sin(0.7 * t) + 0.3 * t);
    e_dot = Vector3(0.4 * 1.3 * std::cos(1.3 * t + 0.5), 0.3 * 1.1 * std::cos(1.1 * t), 0.5 * 0.7 * std::cos(0.7 * t) + 0.3);
  }
  Matrix3 rotation(double t) const {
    Vector3 e, e_dot;
    angles(t, e, e_dot);
    return (Eigen::AngleAxisd(e.z(), Vector3::UnitZ()) * Eigen::AngleAxisd(e.y(), Vector3::UnitY()) *
            Eigen::AngleAxisd(e.x(), Vector3::UnitX()))
        .toRotationMatrix();
  }
  Vector3 position(double t) const {
    return Vector3(2.0 * std::sin(0.8 * t), 1.5 * std::sin(0.6 * t + 0.3), 0.4 * std::sin(1.7 * t));
  }
  Vector3 velocity(double t) const {
    return Vector3(2.0 * 0.8 * std::cos(0.8 * t), 1.5 * 0.6 * std::cos(0.6 * t + 0.3), 0.4 * 1.7 * std::cos(1.7 * t));
  }
  Vector3 acceleration(double t) const {
    return Vector3(-2.0 * 0.64 * std::sin(0.8 * t), -1.5 * 0.36 * std::sin(0.6 * t + 0.3), -0.4 * 2.89 * std::sin(1.7 * t));
  }
  /// Angular rate in the body frame for ZYX Euler angles.
  Vector3 gyro(double t) const {
    Vector3 e, d;
    angles(t, e, d);
    const double sr = std::sin(e.x()), cr = std::cos(e.x()), sp = std::sin(e.y()), cp = std::cos(e.y());
    return Vector3(d.x() - d.z() * sp, d.y() * cr + d.z() * sr * cp, -d.y() * sr + d.z() * cr * cp);
  }
  /// Specific force in the body frame.
  Vector3 acc(double t) const { return rotation(t).transpose() * (acceleration(t) - gravity); }

  NavState state(double t) const {
    NavState s;
    s.T_world_imu.linear() = rotation(t);
    s.T_world_imu.translation() = position(t);
    s.v_world = velocity(t);
    return s;
  }
  ImuSample sample(double t, const ImuBias& bias = {}) const {
    ImuSample s;
    s.stamp = t;
    s.acc = acc(t) + bias.acc;
    s.gyro = gyro(t) + bias.gyro;
    return s;
  }
  /// Samples at `rate` [Hz] from t0 (first stamp t0 + phase) up to and including t1.
  std::vector<ImuSample> samples(double t0, double t1, double rate, double phase = 0.0, const ImuBias& bias = {}) const {
    std::vector<ImuSample> out;
    for (int k = 0;; ++k) {
      const double t = t0 + phase + k / rate;
      if (t > t1 + 1e-12) break;
      out.push_back(sample(t, bias));
    }
    return out;
  }
};

/// Constant measured rates: gyro and specific force fixed in the body frame.
inline std::vector<ImuSample> constant_samples(double t0, double t1, double rate, const Vector3& acc, const Vector3& gyro) {
  std::vector<ImuSample> out;
  for (int k = 0;; ++k) {
    const double t = t0 + k / rate;
    if (t > t1 + 1e-12) break;
    out.push_back(ImuSample{t, acc, gyro});
  }
  return out;
}

/// Plain numerical integration of Eqs. (4)-(6) in the world frame, with the nearest-sample hold
/// and `substeps` steps per held piece (the acceleration rotated at each step's middle).
inline NavState integrate_world(const std::vector<ImuSample>& samples, double t_i, double t_j, const NavState& x_i,
                                const ImuBias& bias, const Vector3& gravity, int substeps = 1) {
  NavState x = x_i;
  Matrix3 R = x.T_world_imu.linear();
  Vector3 p = x.T_world_imu.translation();
  Vector3 v = x.v_world;
  for_each_held_interval(samples.data(), samples.size(), t_i, t_j, [&](const ImuSample& s, double dt_total) {
    const double dt = dt_total / substeps;
    const Vector3 w = s.gyro - bias.gyro;
    for (int n = 0; n < substeps; ++n) {
      const Matrix3 R_mid = R * so3_exp(Vector3(w * (0.5 * dt))).toRotationMatrix();
      const Vector3 a_world = R_mid * (s.acc - bias.acc) + gravity;
      p += v * dt + 0.5 * a_world * dt * dt;                // Eq. (6)
      v += a_world * dt;                                    // Eq. (5)
      R = R * so3_exp(Vector3(w * dt)).toRotationMatrix();  // Eq. (4)
    }
  });
  x.T_world_imu.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  x.T_world_imu.translation() = p;
  x.v_world = v;
  return x;
}

inline double rotation_error(const Matrix3& a, const Matrix3& b) { return so3_log(Matrix3(a.transpose() * b)).norm(); }

}  // namespace tether::test
