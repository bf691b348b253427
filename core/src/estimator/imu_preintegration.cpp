#include <tether/estimator/imu_preintegration.hpp>

#include <tether/lie.hpp>

#include <cmath>
#include <string>

namespace tether {

namespace {

bool finite(const Vector3& v) { return v.allFinite(); }

}  // namespace

ImuPreintegration::ImuPreintegration(const ImuPreintegrationSettings& settings, const ImuBias& bias_hat)
    : settings_(settings), bias_hat_(bias_hat) {}

void ImuPreintegration::reset(const ImuBias& bias_hat) {
  bias_hat_ = bias_hat;
  delta_t_ = 0.0;
  delta_R_.setIdentity();
  delta_v_.setZero();
  delta_p_.setZero();
  d_R_d_bg_.setZero();
  d_v_d_ba_.setZero();
  d_v_d_bg_.setZero();
  d_p_d_ba_.setZero();
  d_p_d_bg_.setZero();
  covariance_.setZero();
  longest_hold_ = 0.0;
  measurements_.clear();
}

bool ImuPreintegration::integrate_measurement(const Vector3& acc, const Vector3& gyro, double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt) || !finite(acc) || !finite(gyro)) return false;
  measurements_.push_back(Measurement{acc, gyro, dt});
  step(measurements_.back());
  return true;
}

void ImuPreintegration::step(const Measurement& m) {
  const double dt = m.dt;
  const double dt2 = dt * dt;
  const Vector3 a = m.acc - bias_hat_.acc;     // bias-corrected specific force
  const Vector3 w = m.gyro - bias_hat_.gyro;   // bias-corrected rate
  const Vector3 phi = w * dt;
  const Matrix3 dR_inc = so3_exp(phi).toRotationMatrix();
  const Matrix3 Jr = so3_right_jacobian(phi);
  const Matrix3 R = delta_R_;  // Delta R_ik, before the step
  const Matrix3 R_a_skew = R * skew(a);

  // Covariance, Forster Eq. (62): Sigma <- A Sigma A^T + B Sigma_eta B^T, block-wise
  // (A = [dR_inc^T 0 0; -R[a]x dt I 0; -0.5 R[a]x dt^2 I dt I]).
  {
    Eigen::Matrix<double, 9, 9> A = Eigen::Matrix<double, 9, 9>::Identity();
    A.block<3, 3>(0, 0) = dR_inc.transpose();
    A.block<3, 3>(3, 0) = -R_a_skew * dt;
    A.block<3, 3>(6, 0) = -0.5 * R_a_skew * dt2;
    A.block<3, 3>(6, 3) = Matrix3::Identity() * dt;
    Matrix9 cov = A * covariance_ * A.transpose();
    // Discrete noise of a sample held for dt: Cov(eta_d) = sigma^2 / dt.
    const double var_g = settings_.noise.gyro_noise * settings_.noise.gyro_noise / dt;
    const double var_a = settings_.noise.acc_noise * settings_.noise.acc_noise / dt;
    const Matrix3 Bg = Jr * dt;
    cov.block<3, 3>(0, 0) += var_g * Bg * Bg.transpose();
    // Acc noise enters v with R dt and p with 0.5 R dt^2 (R R^T = I).
    cov.block<3, 3>(3, 3) += var_a * dt2 * Matrix3::Identity();
    cov.block<3, 3>(3, 6) += var_a * 0.5 * dt2 * dt * Matrix3::Identity();
    cov.block<3, 3>(6, 3) += var_a * 0.5 * dt2 * dt * Matrix3::Identity();
    cov.block<3, 3>(6, 6) += var_a * 0.25 * dt2 * dt2 * Matrix3::Identity();
    covariance_ = 0.5 * (cov + cov.transpose());
  }

  // Bias Jacobians (Forster Appendix B), right-hand sides at step k.
  d_p_d_ba_ += d_v_d_ba_ * dt - 0.5 * R * dt2;
  d_p_d_bg_ += d_v_d_bg_ * dt - 0.5 * R_a_skew * d_R_d_bg_ * dt2;
  d_v_d_ba_ -= R * dt;
  d_v_d_bg_ -= R_a_skew * d_R_d_bg_ * dt;
  d_R_d_bg_ = dR_inc.transpose() * d_R_d_bg_ - Jr * dt;

  // Eqs. (4)-(6) in the frame of i, without gravity and initial velocity.
  delta_p_ += delta_v_ * dt + 0.5 * R * a * dt2;
  delta_v_ += R * a * dt;
  delta_R_ = R * dR_inc;
  // Keep Delta R orthonormal over long integrations.
  delta_R_ = Eigen::Quaterniond(delta_R_).normalized().toRotationMatrix();
  delta_t_ += dt;
  longest_hold_ = std::max(longest_hold_, dt);
}

Status ImuPreintegration::integrate(const ImuSample* samples, std::size_t count, double t_i, double t_j) {
  if (!std::isfinite(t_i) || !std::isfinite(t_j) || t_j < t_i) {
    return Status::error(Status::Code::kInvalidArgument,
                         "imu preintegration: interval [" + std::to_string(t_i) + ", " + std::to_string(t_j) +
                             "] is not a finite, non-decreasing interval");
  }
  if (count == 0) {
    return Status::error(Status::Code::kInsufficientData, "imu preintegration: no IMU sample");
  }
  for (std::size_t k = 0; k < count; ++k) {
    const ImuSample& s = samples[k];
    if (!std::isfinite(s.stamp) || !finite(s.acc) || !finite(s.gyro)) {
      return Status::error(Status::Code::kInvalidArgument,
                           "imu preintegration: sample " + std::to_string(k) + " is not finite");
    }
    if (k > 0 && !(s.stamp > samples[k - 1].stamp)) {
      return Status::error(Status::Code::kInvalidArgument,
                           "imu preintegration: sample " + std::to_string(k) + " stamp " +
                               std::to_string(s.stamp) + " does not increase");
    }
  }
  for_each_zoh_interval(samples, count, t_i, t_j,
                        [this](const ImuSample& s, double dt) { integrate_measurement(s.acc, s.gyro, dt); });
  return Status::ok();
}

void ImuPreintegration::reintegrate(const ImuBias& bias_hat) {
  std::vector<Measurement> measurements = std::move(measurements_);
  reset(bias_hat);
  measurements_ = std::move(measurements);
  for (const Measurement& m : measurements_) step(m);
}

Matrix3 ImuPreintegration::corrected_delta_R(const ImuBias& bias) const {
  const Vector3 dbg = bias.gyro - bias_hat_.gyro;
  return delta_R_ * so3_exp(Vector3(d_R_d_bg_ * dbg)).toRotationMatrix();  // Forster Eq. (44)
}

Vector3 ImuPreintegration::corrected_delta_v(const ImuBias& bias) const {
  return delta_v_ + d_v_d_ba_ * (bias.acc - bias_hat_.acc) + d_v_d_bg_ * (bias.gyro - bias_hat_.gyro);
}

Vector3 ImuPreintegration::corrected_delta_p(const ImuBias& bias) const {
  return delta_p_ + d_p_d_ba_ * (bias.acc - bias_hat_.acc) + d_p_d_bg_ * (bias.gyro - bias_hat_.gyro);
}

NavState ImuPreintegration::predict(const NavState& state_i, const ImuBias& bias_i) const {
  const Matrix3 R_i = state_i.T_world_imu.linear();
  const Vector3& p_i = state_i.T_world_imu.translation();
  const Vector3& g = settings_.gravity_world;
  const double dt = delta_t_;
  NavState j;
  Matrix3 R_j = R_i * corrected_delta_R(bias_i);
  j.T_world_imu.linear() = Eigen::Quaterniond(R_j).normalized().toRotationMatrix();
  j.T_world_imu.translation() = p_i + state_i.v_world * dt + 0.5 * g * dt * dt + R_i * corrected_delta_p(bias_i);
  j.v_world = state_i.v_world + g * dt + R_i * corrected_delta_v(bias_i);
  return j;
}

Vector9 ImuPreintegration::residual(const NavState& state_i, const ImuBias& bias_i, const NavState& state_j,
                                    ImuResidualJacobians* jacobians) const {
  const Matrix3 R_i = state_i.T_world_imu.linear();
  const Matrix3 R_j = state_j.T_world_imu.linear();
  const Vector3& p_i = state_i.T_world_imu.translation();
  const Vector3& p_j = state_j.T_world_imu.translation();
  const Vector3& v_i = state_i.v_world;
  const Vector3& v_j = state_j.v_world;
  const Vector3& g = settings_.gravity_world;
  const double dt = delta_t_;

  const Vector3 dbg = bias_i.gyro - bias_hat_.gyro;
  const Vector3 dR_correction = d_R_d_bg_ * dbg;
  const Matrix3 dR = delta_R_ * so3_exp(dR_correction).toRotationMatrix();
  const Matrix3 R_it = R_i.transpose();

  // Eq. (7), each term as a vector.
  const Matrix3 E = dR.transpose() * R_it * R_j;
  const Vector3 r_R = so3_log(E);
  const Vector3 y = R_it * (v_j - v_i - g * dt);
  const Vector3 z = R_it * (p_j - p_i - v_i * dt - 0.5 * g * dt * dt);
  Vector9 r;
  r.segment<3>(0) = r_R;
  r.segment<3>(3) = y - corrected_delta_v(bias_i);
  r.segment<3>(6) = z - corrected_delta_p(bias_i);
  if (jacobians == nullptr) return r;

  const Matrix3 Jr_inv = so3_right_jacobian_inverse(r_R);
  ImuResidualJacobians& J = *jacobians;
  J.d_pose_i.setZero();
  J.d_v_i.setZero();
  J.d_bias_i.setZero();
  J.d_pose_j.setZero();
  J.d_v_j.setZero();

  // Pose i: R_i Exp(omega), p_i + R_i v.
  J.d_pose_i.block<3, 3>(0, 0) = -Jr_inv * R_j.transpose() * R_i;
  J.d_pose_i.block<3, 3>(3, 0) = skew(y);
  J.d_pose_i.block<3, 3>(6, 0) = skew(z);
  J.d_pose_i.block<3, 3>(6, 3) = -Matrix3::Identity();
  // Velocity i (world, additive).
  J.d_v_i.block<3, 3>(3, 0) = -R_it;
  J.d_v_i.block<3, 3>(6, 0) = -R_it * dt;
  // Bias i [acc; gyro]: through the first-order correction.
  J.d_bias_i.block<3, 3>(0, 3) = -Jr_inv * E.transpose() * so3_right_jacobian(dR_correction) * d_R_d_bg_;
  J.d_bias_i.block<3, 3>(3, 0) = -d_v_d_ba_;
  J.d_bias_i.block<3, 3>(3, 3) = -d_v_d_bg_;
  J.d_bias_i.block<3, 3>(6, 0) = -d_p_d_ba_;
  J.d_bias_i.block<3, 3>(6, 3) = -d_p_d_bg_;
  // Pose j: R_j Exp(omega), p_j + R_j v.
  J.d_pose_j.block<3, 3>(0, 0) = Jr_inv;
  J.d_pose_j.block<3, 3>(6, 3) = R_it * R_j;
  // Velocity j.
  J.d_v_j.block<3, 3>(3, 0) = R_it;
  return r;
}

}  // namespace tether
