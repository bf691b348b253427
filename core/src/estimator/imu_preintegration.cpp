#include <tether/engine/estimator/imu_preintegration.hpp>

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
  delta_q_.setIdentity();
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

namespace {

// Exp(phi) and Jr(phi), and the same at phi / 2, from one sin/cos pair (the half angle's).
struct StepRotations {
  Eigen::Quaterniond q, q_half;
  Matrix3 E, E_half, Jr, Jr_half;
};

void step_rotations(const Vector3& phi, StepRotations& out) {
  const Vector3 half = 0.5 * phi;
  out.q_half = so3_exp(half);
  out.q = out.q_half * out.q_half;
  out.E_half = out.q_half.toRotationMatrix();
  out.E = out.q.toRotationMatrix();
  out.Jr = so3_right_jacobian(phi);
  out.Jr_half = so3_right_jacobian(half);
}

}  // namespace

void ImuPreintegration::step(const Measurement& m) {
  const double dt = m.dt;
  const double dt2 = dt * dt;
  const Vector3 a = m.acc - bias_hat_.acc;    // bias-corrected specific force
  const Vector3 w = m.gyro - bias_hat_.gyro;  // bias-corrected rate
  StepRotations rot;
  step_rotations(w * dt, rot);
  const Matrix3& E = rot.E;
  const Matrix3& E_half = rot.E_half;
  const Matrix3 R = delta_R_;        // Delta R at the start of the step
  const Matrix3 R_mid = R * E_half;  // ... and at its middle, where the acceleration is rotated
  const Matrix3 R_mid_a = R_mid * skew(a);

  // Covariance of [phi; v; p] (Forster Sec. V-A, with the mid-step rotation):
  //   phi' = E^T phi + Jr dt eta_g,  phi_mid = E_half^T phi + Jr_half dt/2 eta_g
  //   v' = v - R_mid [a]x phi_mid dt + R_mid eta_a dt
  //   p' = p + v dt - 0.5 R_mid [a]x phi_mid dt^2 + 0.5 R_mid eta_a dt^2
  // with discrete noise Cov(eta) = sigma^2 / dt for a sample held over dt. Sigma' = A Sigma A^T +
  // B Q B^T with A = [E^T 0 0; C dt I 0; C dt^2/2 I dt I], C = -R_mid [a]x E_half^T, in 3x3 blocks.
  {
    const Matrix3 C = -R_mid_a * E_half.transpose();
    const Matrix3 Cv = C * dt;
    const Matrix3 Cp = C * (0.5 * dt2);
    Matrix9& P = covariance_;
    // T = A P (block rows).
    Eigen::Matrix<double, 3, 9> T0, T1, T2;
    T0.noalias() = E.transpose() * P.topRows<3>();
    T1 = P.middleRows<3>(3);
    T1.noalias() += Cv * P.topRows<3>();
    T2 = P.bottomRows<3>();
    T2 += dt * P.middleRows<3>(3);
    T2.noalias() += Cp * P.topRows<3>();
    // A P A^T = T A^T (block columns; symmetric, so the lower blocks mirror the upper ones).
    Matrix3 S00, S01, S02, S11, S12, S22;
    S00.noalias() = T0.leftCols<3>() * E;
    S01 = T0.middleCols<3>(3);
    S01.noalias() += T0.leftCols<3>() * Cv.transpose();
    S02 = T0.rightCols<3>() + dt * T0.middleCols<3>(3);
    S02.noalias() += T0.leftCols<3>() * Cp.transpose();
    S11 = T1.middleCols<3>(3);
    S11.noalias() += T1.leftCols<3>() * Cv.transpose();
    S12 = T1.rightCols<3>() + dt * T1.middleCols<3>(3);
    S12.noalias() += T1.leftCols<3>() * Cp.transpose();
    S22 = T2.rightCols<3>() + dt * T2.middleCols<3>(3);
    S22.noalias() += T2.leftCols<3>() * Cp.transpose();
    // Noise: gyro enters [Jr dt; -R_mid[a]x Jr_half dt^2/2; -R_mid[a]x Jr_half dt^3/4], acc
    // [0; R_mid dt; R_mid dt^2/2] (R_mid R_mid^T = I).
    const double var_g = settings_.noise.gyro_noise * settings_.noise.gyro_noise / dt;
    const double var_a = settings_.noise.acc_noise * settings_.noise.acc_noise / dt;
    const Matrix3 G0 = rot.Jr * dt;
    const Matrix3 G1 = -R_mid_a * rot.Jr_half * (0.5 * dt2);
    const Matrix3 G2 = 0.5 * dt * G1;
    S00.noalias() += var_g * G0 * G0.transpose();
    S01.noalias() += var_g * G0 * G1.transpose();
    S02.noalias() += var_g * G0 * G2.transpose();
    const Matrix3 G11 = var_g * G1 * G1.transpose();
    S11 += G11 + Matrix3::Identity() * (var_a * dt2);
    S12 += 0.5 * dt * G11 + Matrix3::Identity() * (var_a * 0.5 * dt2 * dt);
    S22 += 0.25 * dt2 * G11 + Matrix3::Identity() * (var_a * 0.25 * dt2 * dt2);
    P.block<3, 3>(0, 0) = 0.5 * (S00 + S00.transpose());
    P.block<3, 3>(0, 3) = S01;
    P.block<3, 3>(3, 0) = S01.transpose();
    P.block<3, 3>(0, 6) = S02;
    P.block<3, 3>(6, 0) = S02.transpose();
    P.block<3, 3>(3, 3) = 0.5 * (S11 + S11.transpose());
    P.block<3, 3>(3, 6) = S12;
    P.block<3, 3>(6, 3) = S12.transpose();
    P.block<3, 3>(6, 6) = 0.5 * (S22 + S22.transpose());
  }

  // Bias Jacobians (Forster Appendix B), all right-hand sides at the start of the step.
  // The mid-step rotation's gyro-bias Jacobian: R_mid(bg + d) = R_mid Exp(J_mid d).
  const Matrix3 J_mid = E_half.transpose() * d_R_d_bg_ - rot.Jr_half * (0.5 * dt);
  d_p_d_ba_ += d_v_d_ba_ * dt - 0.5 * R_mid * dt2;
  d_p_d_bg_ += d_v_d_bg_ * dt - 0.5 * R_mid_a * J_mid * dt2;
  d_v_d_ba_ -= R_mid * dt;
  d_v_d_bg_ -= R_mid_a * J_mid * dt;
  d_R_d_bg_ = E.transpose() * d_R_d_bg_ - rot.Jr * dt;

  // Eqs. (4)-(6) in the frame of i, without gravity and initial velocity.
  const Vector3 dv = R_mid * a * dt;
  delta_p_ += (delta_v_ + 0.5 * dv) * dt;
  delta_v_ += dv;
  // Delta R is carried as a unit quaternion (no drift from orthonormality).
  delta_q_ = (delta_q_ * rot.q).normalized();
  delta_R_ = delta_q_.toRotationMatrix();
  delta_t_ += dt;
}

Status ImuPreintegration::integrate(const ImuSample* samples, std::size_t count, double t_i, double t_j) {
  if (!std::isfinite(t_i) || !std::isfinite(t_j) || t_j < t_i) {
    return Status::error(Status::Code::kInvalidArgument, "imu preintegration: interval [" + std::to_string(t_i) + ", " +
                                                             std::to_string(t_j) + "] is not a finite, non-decreasing interval");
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
      return Status::error(Status::Code::kInvalidArgument, "imu preintegration: sample " + std::to_string(k) + " is not finite");
    }
    if (k > lo && !(s.stamp > samples[k - 1].stamp)) {
      return Status::error(Status::Code::kInvalidArgument, "imu preintegration: sample " + std::to_string(k) + " stamp " +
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
