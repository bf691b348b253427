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
  longest_gap_ = 0.0;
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
  const Vector3 a = m.acc - bias_hat_.acc;    // bias-corrected specific force
  const Vector3 w = m.gyro - bias_hat_.gyro;  // bias-corrected rate
  const Matrix3 E = so3_exp(Vector3(w * dt)).toRotationMatrix();
  const Matrix3 Jr = so3_right_jacobian(Vector3(w * dt));
  const Matrix3 E_half = so3_exp(Vector3(w * (0.5 * dt))).toRotationMatrix();
  const Matrix3 Jr_half = so3_right_jacobian(Vector3(w * (0.5 * dt)));
  const Matrix3 R = delta_R_;          // Delta R at the start of the step
  const Matrix3 R_mid = R * E_half;    // ... and at its middle, where the acceleration is rotated
  const Matrix3 R_mid_a = R_mid * skew(a);

  // Covariance of [phi; v; p] (Forster Sec. V-A, with the mid-step rotation):
  //   phi' = E^T phi + Jr dt eta_g,  phi_mid = E_half^T phi + Jr_half dt/2 eta_g
  //   v' = v - R_mid [a]x phi_mid dt + R_mid eta_a dt
  //   p' = p + v dt - 0.5 R_mid [a]x phi_mid dt^2 + 0.5 R_mid eta_a dt^2
  // with discrete noise Cov(eta) = sigma^2 / dt for a sample held over dt.
  {
    Matrix9 A = Matrix9::Identity();
    A.block<3, 3>(0, 0) = E.transpose();
    const Matrix3 C = -R_mid_a * E_half.transpose();
    A.block<3, 3>(3, 0) = C * dt;
    A.block<3, 3>(6, 0) = 0.5 * C * dt2;
    A.block<3, 3>(6, 3) = Matrix3::Identity() * dt;
    Eigen::Matrix<double, 9, 3> Bg, Ba;
    Bg.block<3, 3>(0, 0) = Jr * dt;
    Bg.block<3, 3>(3, 0) = -R_mid_a * Jr_half * (0.5 * dt2);
    Bg.block<3, 3>(6, 0) = -R_mid_a * Jr_half * (0.25 * dt2 * dt);
    Ba.block<3, 3>(0, 0).setZero();
    Ba.block<3, 3>(3, 0) = R_mid * dt;
    Ba.block<3, 3>(6, 0) = R_mid * (0.5 * dt2);
    const double var_g = settings_.noise.gyro_noise * settings_.noise.gyro_noise / dt;
    const double var_a = settings_.noise.acc_noise * settings_.noise.acc_noise / dt;
    Matrix9 cov = A * covariance_ * A.transpose();
    cov.noalias() += var_g * Bg * Bg.transpose();
    cov.noalias() += var_a * Ba * Ba.transpose();
    covariance_ = 0.5 * (cov + cov.transpose());
  }

  // Bias Jacobians (Forster Appendix B), all right-hand sides at the start of the step.
  // The mid-step rotation's gyro-bias Jacobian: R_mid(bg + d) = R_mid Exp(J_mid d).
  const Matrix3 J_mid = E_half.transpose() * d_R_d_bg_ - Jr_half * (0.5 * dt);
  d_p_d_ba_ += d_v_d_ba_ * dt - 0.5 * R_mid * dt2;
  d_p_d_bg_ += d_v_d_bg_ * dt - 0.5 * R_mid_a * J_mid * dt2;
  d_v_d_ba_ -= R_mid * dt;
  d_v_d_bg_ -= R_mid_a * J_mid * dt;
  d_R_d_bg_ = E.transpose() * d_R_d_bg_ - Jr * dt;

  // Eqs. (4)-(6) in the frame of i, without gravity and initial velocity.
  delta_p_ += delta_v_ * dt + 0.5 * R_mid * a * dt2;
  delta_v_ += R_mid * a * dt;
  // Re-orthonormalized: Delta R stays a rotation over long integrations.
  delta_R_ = Eigen::Quaterniond(R * E).normalized().toRotationMatrix();
  delta_t_ += dt;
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
  // The samples that the hold uses, one more on each side (their stamps bound the cells).
  const std::size_t first = held_sample_index(samples, count, t_i);
  std::size_t last = held_sample_index(samples, count, t_j);
  if (last < first) last = first;  // only with unsorted stamps, caught below
  const std::size_t lo = first == 0 ? 0 : first - 1;
  const std::size_t hi = std::min(last + 1, count - 1);
  for (std::size_t k = lo; k <= hi; ++k) {
    const ImuSample& s = samples[k];
    if (!std::isfinite(s.stamp) || !finite(s.acc) || !finite(s.gyro)) {
      return Status::error(Status::Code::kInvalidArgument,
                           "imu preintegration: sample " + std::to_string(k) + " is not finite");
    }
    if (k > lo && !(s.stamp > samples[k - 1].stamp)) {
      return Status::error(Status::Code::kInvalidArgument,
                           "imu preintegration: sample " + std::to_string(k) + " stamp " +
                               std::to_string(s.stamp) + " does not increase");
    }
  }
  // Stretches without a sample, the ends of [t_i, t_j] included.
  double previous = t_i;
  for (std::size_t k = lo; k <= hi; ++k) {
    if (samples[k].stamp <= t_i || samples[k].stamp > t_j) continue;
    longest_gap_ = std::max(longest_gap_, samples[k].stamp - previous);
    previous = samples[k].stamp;
  }
  longest_gap_ = std::max(longest_gap_, t_j - previous);
  for_each_held_interval(samples + lo, hi - lo + 1, t_i, t_j,
                         [this](const ImuSample& s, double dt) { integrate_measurement(s.acc, s.gyro, dt); });
  return Status::ok();
}

void ImuPreintegration::reintegrate(const ImuBias& bias_hat) {
  std::vector<Measurement> measurements = std::move(measurements_);
  const double longest_gap = longest_gap_;
  reset(bias_hat);
  longest_gap_ = longest_gap;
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
