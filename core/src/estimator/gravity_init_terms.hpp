// The terms of the gravity initializer's batch problem (paper Eqs. 10-12), apart from the
// initializer's bookkeeping: the gyro path that deskews and predicts before the bias is known, and
// the Ceres cost functors of the relative-pose, gauge, up-direction and bias-prior residuals.
// Internal to core/src/estimator (gravity_init.cpp); not installed.
#pragma once

#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/lie.hpp>
#include <tether/types.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <vector>

namespace tether::gravity_init_terms {

/// Rotation of the IMU from t0 to t (R_imu(t0)_imu(t)) integrated from the gyro with the
/// preintegration's nearest-sample hold; the gyro bias is not known yet and taken as zero.
class GyroPath {
 public:
  GyroPath(const std::vector<ImuSample>& imu, double t0, double t1) : t0_(t0) {
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    double t = t0;
    for_each_held_interval(imu.data(), imu.size(), t0, t1, [&](const ImuSample& s, double dt) {
      starts_.push_back(t);
      q_.push_back(q);
      w_.push_back(s.gyro);
      q = (q * so3_exp(Vector3(s.gyro * dt))).normalized();
      t += dt;
    });
  }
  Eigen::Quaterniond at(double t) const {
    if (starts_.empty() || t <= t0_) return Eigen::Quaterniond::Identity();
    const auto it = std::upper_bound(starts_.begin(), starts_.end(), t);
    const std::size_t k = static_cast<std::size_t>(it - starts_.begin()) - 1;
    return q_[k] * so3_exp(Vector3(w_[k] * (t - starts_[k])));
  }

 private:
  double t0_;
  std::vector<double> starts_;
  std::vector<Eigen::Quaterniond> q_;
  std::vector<Vector3> w_;
};

/// e^RP of Eq. (10): the relative pose T_i^-1 T_j against the odometry's, [rotation; translation]
/// in the frame of the measured pose, whitened by fixed sigmas.
struct RelativePoseError {
  Eigen::Quaterniond q_meas_inv;
  Vector3 t_meas;
  double inv_sigma_rotation;
  double inv_sigma_translation;

  template <typename T>
  bool operator()(const T* x_i, const T* x_j, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> t_i(x_i), t_j(x_j);
    const Eigen::Map<const Eigen::Quaternion<T>> q_i(x_i + 3), q_j(x_j + 3);
    const Eigen::Quaternion<T> q_meas_inv_t = q_meas_inv.cast<T>();
    const Eigen::Quaternion<T> q_error = q_meas_inv_t * (q_i.conjugate() * q_j);
    const Vec3 t_error = q_meas_inv_t * (q_i.conjugate() * (t_j - t_i) - t_meas.cast<T>());
    const Vec3 r_rotation = so3_log(q_error);
    for (int k = 0; k < 3; ++k) {
      residual[k] = r_rotation[k] * T(inv_sigma_rotation);
      residual[3 + k] = t_error[k] * T(inv_sigma_translation);
    }
    return true;
  }
};

/// The gauge: position and yaw (rotation about world z) of the first frame, held at their initial
/// values. Roll and pitch are free: they are what the problem estimates.
struct GaugePrior {
  Eigen::Quaterniond q_ref_inv;
  Vector3 t_ref;
  Vector3 up_in_ref;  ///< world z in the reference IMU frame: the yaw component of a right perturbation
  double inv_sigma;

  template <typename T>
  bool operator()(const T* x, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> t(x);
    const Eigen::Map<const Eigen::Quaternion<T>> q(x + 3);
    const Vec3 phi = so3_log(Eigen::Quaternion<T>(q_ref_inv.cast<T>() * q));
    for (int k = 0; k < 3; ++k) residual[k] = (t[k] - T(t_ref[k])) * T(inv_sigma);
    residual[3] = up_in_ref.cast<T>().dot(phi) * T(inv_sigma);
    return true;
  }
};

/// The last frame's gravity direction known from elsewhere (a gravity-aligned map): world up as
/// the estimate sees it in the IMU frame, against the given one. The cross product leaves the
/// rotation about up free (two effective residuals; its magnitude is the sine of the angle).
struct UpDirectionPrior {
  Vector3 up_imu;  ///< unit: world z in the last IMU frame, as given
  double inv_sigma;

  template <typename T>
  bool operator()(const T* x, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Eigen::Quaternion<T>> q(x + 3);
    const Vec3 up_estimated = q.conjugate() * Vec3(T(0), T(0), T(1));
    const Vec3 r = up_estimated.cross(up_imu.cast<T>());
    for (int k = 0; k < 3; ++k) residual[k] = r[k] * T(inv_sigma);
    return true;
  }
};

/// Zero-mean prior on the window's bias [acc; gyro].
struct BiasPrior {
  double inv_sigma_acc;
  double inv_sigma_gyro;

  template <typename T>
  bool operator()(const T* b, T* residual) const {
    for (int k = 0; k < 3; ++k) {
      residual[k] = b[k] * T(inv_sigma_acc);
      residual[3 + k] = b[3 + k] * T(inv_sigma_gyro);
    }
    return true;
  }
};

}  // namespace tether::gravity_init_terms
