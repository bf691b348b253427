// ImuPreintegration against plain numerical integration, closed forms and finite differences.
#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/lie.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <random>

#include "synthetic_imu.hpp"

namespace tether {
namespace {

using test::constant_samples;
using test::integrate_world;
using test::rotation_error;
using test::SinusoidTrajectory;

// Central differences of f: R^n -> R^9 around zero.
template <int N>
Eigen::Matrix<double, 9, N> numeric_jacobian(const std::function<Vector9(const Eigen::Matrix<double, N, 1>&)>& f, double h) {
  Eigen::Matrix<double, 9, N> J;
  for (int k = 0; k < N; ++k) {
    Eigen::Matrix<double, N, 1> d = Eigen::Matrix<double, N, 1>::Zero();
    d[k] = h;
    J.col(k) = (f(d) - f(-d)) / (2.0 * h);
  }
  return J;
}

double relative_error(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& expected) {
  return (actual - expected).norm() / std::max(expected.norm(), 1e-12);
}

NavState perturbed(const NavState& s, const Vector6& xi, const Vector3& dv) {
  NavState out;
  out.T_world_imu = s.T_world_imu * se3_exp(xi);
  out.v_world = s.v_world + dv;
  return out;
}

TEST(ImuPreintegration, ConstantRatesMatchWorldIntegrationAndClosedForms) {
  const Vector3 acc(0.3, -0.2, 9.9);
  const Vector3 gyro(0.2, -0.1, 0.4);
  const double t_i = 0.0023, t_j = 1.5017;
  NavState x_i;
  x_i.T_world_imu.linear() = so3_exp(Vector3(0.1, -0.3, 0.7)).toRotationMatrix();
  x_i.T_world_imu.translation() = Vector3(1.0, 2.0, -0.5);
  x_i.v_world = Vector3(0.4, -0.3, 0.1);
  const ImuPreintegrationSettings settings;
  const Vector3& g = settings.gravity_world;
  const double T = t_j - t_i;
  const Matrix3 R_i = x_i.T_world_imu.linear();

  // Closed forms for constant body rates: R(t) = R_i Exp(w t), v(t) = v_i + g t + R_i t Jl(w t) a.
  const Matrix3 R_expected = R_i * so3_exp(Vector3(gyro * T)).toRotationMatrix();
  const Vector3 v_expected = x_i.v_world + g * T + R_i * (T * so3_right_jacobian(Vector3(-gyro * T)) * acc);
  const NavState continuous = integrate_world(constant_samples(0.0, 2.0, 200.0, acc, gyro), t_i, t_j, x_i, {}, g, 500);

  double v_error_by_rate[2] = {0.0, 0.0};
  double p_error_by_rate[2] = {0.0, 0.0};
  const double rates[2] = {100.0, 1000.0};
  for (int r = 0; r < 2; ++r) {
    const auto samples = constant_samples(0.0, 2.0, rates[r], acc, gyro);
    ImuPreintegration pre(settings);
    ASSERT_TRUE(pre.integrate(samples, t_i, t_j).is_ok());
    EXPECT_NEAR(pre.delta_t(), T, 1e-12);
    const NavState x_j = pre.predict(x_i, {});
    const NavState plain = integrate_world(samples, t_i, t_j, x_i, {}, g);
    // Same discrete model: agreement to rounding.
    EXPECT_LT((x_j.T_world_imu.translation() - plain.T_world_imu.translation()).norm(), 1e-9);
    EXPECT_LT((x_j.v_world - plain.v_world).norm(), 1e-9);
    EXPECT_LT(rotation_error(x_j.T_world_imu.linear(), plain.T_world_imu.linear()), 1e-12);
    // The zero-order hold is exact for the rotation under constant rates.
    EXPECT_LT(rotation_error(x_j.T_world_imu.linear(), R_expected), 1e-10);
    v_error_by_rate[r] = (x_j.v_world - v_expected).norm();
    p_error_by_rate[r] = (x_j.T_world_imu.translation() - continuous.T_world_imu.translation()).norm();
    std::printf("constant rates, %5.0f Hz: |v - closed form| = %.3e m/s, |p - fine integration| = %.3e m\n", rates[r],
                v_error_by_rate[r], p_error_by_rate[r]);
  }
  EXPECT_LT(v_error_by_rate[1], 5e-3);
  EXPECT_LT(p_error_by_rate[1], 5e-3);
  // Second order in the sample period: 10x the rate, about 100x less error.
  EXPECT_LT(v_error_by_rate[1], v_error_by_rate[0] / 30.0);
  EXPECT_LT(p_error_by_rate[1], p_error_by_rate[0] / 30.0);
}

TEST(ImuPreintegration, SyntheticGyroFormulaIsTheRotationRate) {
  const SinusoidTrajectory traj;
  for (double t : {0.1, 0.7, 1.9, 3.3}) {
    const double h = 1e-6;
    const Vector3 numeric = so3_log(Matrix3(traj.rotation(t - h).transpose() * traj.rotation(t + h))) / (2.0 * h);
    EXPECT_LT((numeric - traj.gyro(t)).norm(), 1e-6);
    const Vector3 a_numeric = (traj.velocity(t + h) - traj.velocity(t - h)) / (2.0 * h);
    EXPECT_LT((a_numeric - traj.acceleration(t)).norm(), 1e-6);
    const Vector3 v_numeric = (traj.position(t + h) - traj.position(t - h)) / (2.0 * h);
    EXPECT_LT((v_numeric - traj.velocity(t)).norm(), 1e-6);
  }
}

TEST(ImuPreintegration, SinusoidMatchesAnalyticTrajectory) {
  const SinusoidTrajectory traj;
  const double t_i = 0.31, t_j = 2.31;
  const NavState x_i = traj.state(t_i);
  const NavState truth = traj.state(t_j);
  const double rates[3] = {100.0, 400.0, 1600.0};
  double p_err[3], v_err[3], r_err[3];
  for (int r = 0; r < 3; ++r) {
    const auto samples = traj.samples(0.0, 3.0, rates[r], 0.0007);
    ImuPreintegration pre;
    ASSERT_TRUE(pre.integrate(samples, t_i, t_j).is_ok());
    const NavState x_j = pre.predict(x_i, {});
    const NavState plain = integrate_world(samples, t_i, t_j, x_i, {}, pre.settings().gravity_world);
    EXPECT_LT((x_j.T_world_imu.translation() - plain.T_world_imu.translation()).norm(), 1e-9);
    EXPECT_LT((x_j.v_world - plain.v_world).norm(), 1e-9);
    EXPECT_LT(rotation_error(x_j.T_world_imu.linear(), plain.T_world_imu.linear()), 1e-12);
    p_err[r] = (x_j.T_world_imu.translation() - truth.T_world_imu.translation()).norm();
    v_err[r] = (x_j.v_world - truth.v_world).norm();
    r_err[r] = rotation_error(x_j.T_world_imu.linear(), truth.T_world_imu.linear());
    std::printf("sinusoid over 2 s, %5.0f Hz: position %.3e m, velocity %.3e m/s, rotation %.3e rad\n", rates[r], p_err[r],
                v_err[r], r_err[r]);
  }
  // At 100 Hz the discretization error over 2 s of this motion is a fraction of a millimetre.
  EXPECT_LT(p_err[0], 1e-3);
  EXPECT_LT(v_err[0], 1e-3);
  EXPECT_LT(r_err[0], 1e-4);
  // Second order: 4x the rate, about 16x less error (until rounding, at 1600 Hz).
  EXPECT_LT(p_err[1], p_err[0] / 8.0);
  EXPECT_LT(v_err[1], v_err[0] / 8.0);
  EXPECT_LT(r_err[1], r_err[0] / 8.0);
}

TEST(ImuPreintegration, BoundariesHoldTheNearestSample) {
  const SinusoidTrajectory traj;
  const auto samples = traj.samples(0.0, 2.0, 100.0);
  // Stamps between samples; splitting the interval at another in-between stamp changes little.
  const double t_i = 0.3047, t_m = 0.6531, t_j = 1.0012;
  ImuPreintegration whole, first, second;
  ASSERT_TRUE(whole.integrate(samples, t_i, t_j).is_ok());
  ASSERT_TRUE(first.integrate(samples, t_i, t_m).is_ok());
  ASSERT_TRUE(second.integrate(samples, t_m, t_j).is_ok());
  EXPECT_NEAR(whole.delta_t(), t_j - t_i, 1e-12);
  EXPECT_NEAR(first.delta_t() + second.delta_t(), t_j - t_i, 1e-12);
  EXPECT_NEAR(whole.longest_gap(), 0.01, 1e-9);
  // 71 held pieces: sample 0.30 over 0.3047..0.305, the 69 cells of 0.31..0.99, sample 1.00 over 0.995..1.0012.
  EXPECT_EQ(whole.num_measurements(), 71u);
  const NavState x_i = traj.state(t_i);
  const NavState direct = whole.predict(x_i, {});
  const NavState chained = second.predict(first.predict(x_i, {}), {});
  EXPECT_LT(rotation_error(direct.T_world_imu.linear(), chained.T_world_imu.linear()), 1e-12);  // ZOH rotation splits exactly
  EXPECT_LT((direct.v_world - chained.v_world).norm(), 1e-3);
  EXPECT_LT((direct.T_world_imu.translation() - chained.T_world_imu.translation()).norm(), 1e-4);

  // Samples starting after t_i: the first one is held backwards.
  const auto late = traj.samples(0.5, 2.0, 100.0);
  ImuPreintegration held;
  ASSERT_TRUE(held.integrate(late, 0.45, 0.6).is_ok());
  EXPECT_NEAR(held.delta_t(), 0.15, 1e-12);
  EXPECT_EQ(held.num_measurements(), 11u);  // sample 0.50 over 0.45..0.505, the cells of 0.51..0.59, 0.60 from 0.595
  EXPECT_NEAR(held.longest_gap(), 0.05, 1e-9);
  // Samples ending before t_j: the last one is held to t_j.
  ImuPreintegration tail;
  ASSERT_TRUE(tail.integrate(samples, 1.95, 2.2).is_ok());
  EXPECT_NEAR(tail.delta_t(), 0.25, 1e-12);
  EXPECT_NEAR(tail.longest_gap(), 0.2, 1e-9);
  // A zero-length interval integrates nothing.
  ImuPreintegration empty;
  ASSERT_TRUE(empty.integrate(samples, 0.5, 0.5).is_ok());
  EXPECT_EQ(empty.num_measurements(), 0u);
}

TEST(ImuPreintegration, RefusesBadInput) {
  const SinusoidTrajectory traj;
  auto samples = traj.samples(0.0, 1.0, 100.0);
  ImuPreintegration pre;
  EXPECT_EQ(pre.integrate(samples, 0.5, 0.4).code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(pre.integrate(std::vector<ImuSample>{}, 0.1, 0.4).code(), Status::Code::kInsufficientData);
  auto unsorted = samples;
  std::swap(unsorted[10], unsorted[11]);
  EXPECT_EQ(pre.integrate(unsorted, 0.0, 0.5).code(), Status::Code::kInvalidArgument);
  auto duplicated = samples;
  duplicated[11].stamp = duplicated[10].stamp;
  EXPECT_EQ(pre.integrate(duplicated, 0.0, 0.5).code(), Status::Code::kInvalidArgument);
  auto nan = samples;
  nan[20].acc.x() = std::nan("");
  EXPECT_EQ(pre.integrate(nan, 0.0, 0.5).code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(pre.num_measurements(), 0u);  // nothing was integrated by the refused calls
  EXPECT_FALSE(pre.integrate_measurement(Vector3::Zero(), Vector3::Zero(), 0.0));
  EXPECT_FALSE(pre.integrate_measurement(Vector3::Zero(), Vector3::Zero(), -0.01));
}

// Preintegration of the sinusoid over [0.31, 1.31] at 200 Hz with a non-zero linearization bias.
ImuPreintegration sinusoid_preintegration(const ImuBias& bias_hat, const ImuBias& true_bias = {}) {
  const SinusoidTrajectory traj;
  ImuPreintegration pre(ImuPreintegrationSettings{}, bias_hat);
  const auto samples = traj.samples(0.0, 2.0, 200.0, 0.0013, true_bias);
  EXPECT_TRUE(pre.integrate(samples, 0.31, 1.31).is_ok());
  return pre;
}

const ImuBias kBiasHat{Vector3(0.05, -0.04, 0.08), Vector3(0.003, -0.002, 0.004)};

TEST(ImuPreintegration, BiasJacobiansMatchFiniteDifferences) {
  const ImuPreintegration pre = sinusoid_preintegration(kBiasHat);
  const double h = 1e-6;
  Eigen::Matrix<double, 9, 6> numeric;  // rows [phi; v; p], columns [ba; bg]
  for (int k = 0; k < 6; ++k) {
    Vector6 d = Vector6::Zero();
    d[k] = h;
    ImuPreintegration plus = pre, minus = pre;
    plus.reintegrate(ImuBias::from_vector(kBiasHat.vector() + d));
    minus.reintegrate(ImuBias::from_vector(kBiasHat.vector() - d));
    numeric.block<3, 1>(0, k) = so3_log(Matrix3(minus.delta_R().transpose() * plus.delta_R())) / (2.0 * h);
    numeric.block<3, 1>(3, k) = (plus.delta_v() - minus.delta_v()) / (2.0 * h);
    numeric.block<3, 1>(6, k) = (plus.delta_p() - minus.delta_p()) / (2.0 * h);
  }
  const double e_R = relative_error(pre.d_R_d_bg(), numeric.block<3, 3>(0, 3));
  const double e_va = relative_error(pre.d_v_d_ba(), numeric.block<3, 3>(3, 0));
  const double e_vg = relative_error(pre.d_v_d_bg(), numeric.block<3, 3>(3, 3));
  const double e_pa = relative_error(pre.d_p_d_ba(), numeric.block<3, 3>(6, 0));
  const double e_pg = relative_error(pre.d_p_d_bg(), numeric.block<3, 3>(6, 3));
  std::printf(
      "bias Jacobians, relative error vs finite differences: dR/dbg %.1e dv/dba %.1e dv/dbg %.1e dp/dba %.1e dp/dbg %.1e\n", e_R,
      e_va, e_vg, e_pa, e_pg);
  EXPECT_LT(e_R, 1e-6);
  EXPECT_LT(e_va, 1e-6);
  EXPECT_LT(e_vg, 1e-6);
  EXPECT_LT(e_pa, 1e-6);
  EXPECT_LT(e_pg, 1e-6);
  // The rotation does not depend on the accelerometer bias.
  EXPECT_LT((numeric.block<3, 3>(0, 0)).norm(), 1e-9);
}

TEST(ImuPreintegration, ResidualJacobiansMatchFiniteDifferences) {
  const SinusoidTrajectory traj;
  const ImuPreintegration pre = sinusoid_preintegration(kBiasHat);
  // States away from the truth and a bias away from bias_hat, so that every term is non-zero.
  Vector6 xi_i, xi_j;
  xi_i << 0.05, -0.03, 0.02, 0.1, -0.2, 0.05;
  xi_j << -0.04, 0.06, 0.03, -0.15, 0.1, 0.2;
  const NavState x_i = perturbed(traj.state(0.31), xi_i, Vector3(0.1, -0.05, 0.02));
  const NavState x_j = perturbed(traj.state(1.31), xi_j, Vector3(-0.1, 0.2, 0.05));
  const ImuBias bias_i{kBiasHat.acc + Vector3(0.02, 0.01, -0.03), kBiasHat.gyro + Vector3(-0.002, 0.003, 0.001)};

  ImuResidualJacobians J;
  const Vector9 r0 = pre.residual(x_i, bias_i, x_j, &J);
  EXPECT_GT(r0.norm(), 0.01);
  EXPECT_EQ((r0 - pre.residual(x_i, bias_i, x_j)).norm(), 0.0);

  const double h = 1e-6;
  const auto J_pose_i =
      numeric_jacobian<6>([&](const Vector6& d) { return pre.residual(perturbed(x_i, d, Vector3::Zero()), bias_i, x_j); }, h);
  const auto J_v_i =
      numeric_jacobian<3>([&](const Vector3& d) { return pre.residual(perturbed(x_i, Vector6::Zero(), d), bias_i, x_j); }, h);
  const auto J_bias_i =
      numeric_jacobian<6>([&](const Vector6& d) { return pre.residual(x_i, ImuBias::from_vector(bias_i.vector() + d), x_j); }, h);
  const auto J_pose_j =
      numeric_jacobian<6>([&](const Vector6& d) { return pre.residual(x_i, bias_i, perturbed(x_j, d, Vector3::Zero())); }, h);
  const auto J_v_j =
      numeric_jacobian<3>([&](const Vector3& d) { return pre.residual(x_i, bias_i, perturbed(x_j, Vector6::Zero(), d)); }, h);

  const double e[5] = {relative_error(J.d_pose_i, J_pose_i), relative_error(J.d_v_i, J_v_i), relative_error(J.d_bias_i, J_bias_i),
                       relative_error(J.d_pose_j, J_pose_j), relative_error(J.d_v_j, J_v_j)};
  std::printf("residual Jacobians, relative error: pose_i %.1e v_i %.1e bias_i %.1e pose_j %.1e v_j %.1e\n", e[0], e[1], e[2],
              e[3], e[4]);
  for (double x : e) EXPECT_LT(x, 1e-6);
}

TEST(ImuPreintegration, ResidualIsZeroAtThePrediction) {
  const SinusoidTrajectory traj;
  const ImuPreintegration pre = sinusoid_preintegration(kBiasHat);
  const ImuBias bias{kBiasHat.acc + Vector3(0.01, 0.0, -0.01), kBiasHat.gyro + Vector3(0.0, 0.001, 0.0)};
  const NavState x_i = traj.state(0.31);
  EXPECT_LT(pre.residual(x_i, bias, pre.predict(x_i, bias)).norm(), 1e-9);
  // With the true (zero) bias the analytic end state has a small residual (discretization only).
  ImuPreintegration exact = sinusoid_preintegration({});
  EXPECT_LT(exact.residual(x_i, {}, traj.state(1.31)).norm(), 5e-3);
}

TEST(ImuPreintegration, BiasCorrectionMatchesReintegration) {
  const ImuPreintegration pre = sinusoid_preintegration(kBiasHat);
  const ImuBias new_bias{kBiasHat.acc + Vector3(0.05, -0.03, 0.04), kBiasHat.gyro + Vector3(0.004, -0.003, 0.005)};
  ImuPreintegration re = pre;
  re.reintegrate(new_bias);
  const double rot_corrected = rotation_error(pre.corrected_delta_R(new_bias), re.delta_R());
  const double rot_uncorrected = rotation_error(pre.delta_R(), re.delta_R());
  const double v_corrected = (pre.corrected_delta_v(new_bias) - re.delta_v()).norm();
  const double v_uncorrected = (pre.delta_v() - re.delta_v()).norm();
  const double p_corrected = (pre.corrected_delta_p(new_bias) - re.delta_p()).norm();
  const double p_uncorrected = (pre.delta_p() - re.delta_p()).norm();
  std::printf(
      "bias correction over 1 s (dba 0.07 m/s^2, dbg 0.007 rad/s): rotation %.2e (uncorrected %.2e) rad, "
      "velocity %.2e (%.2e) m/s, position %.2e (%.2e) m\n",
      rot_corrected, rot_uncorrected, v_corrected, v_uncorrected, p_corrected, p_uncorrected);
  EXPECT_LT(rot_corrected, 1e-5);
  EXPECT_LT(v_corrected, 1e-4);
  EXPECT_LT(p_corrected, 5e-5);
  EXPECT_LT(rot_corrected, 0.01 * rot_uncorrected);
  EXPECT_LT(v_corrected, 0.01 * v_uncorrected);
  EXPECT_LT(p_corrected, 0.01 * p_uncorrected);
}

// The propagated covariance is exactly the first-order propagation of the per-sample noise:
// Sigma = sum_k J_k Q_k J_k^T with J_k = d [phi; v; p] / d (noise of sample k) by finite differences.
TEST(ImuPreintegration, CovarianceIsTheLinearizedNoisePropagation) {
  const SinusoidTrajectory traj;
  ImuPreintegrationSettings settings;
  settings.noise.acc_noise = 0.08;
  settings.noise.gyro_noise = 0.01;
  const auto samples = traj.samples(0.5, 0.7, 200.0);
  const double dt = 0.005;
  auto run = [&](int k, int c, double h) {
    ImuPreintegration pre(settings, kBiasHat);
    for (int n = 0; n < static_cast<int>(samples.size()); ++n) {
      Vector3 acc = samples[n].acc, gyro = samples[n].gyro;
      if (n == k) (c < 3 ? acc[c] : gyro[c - 3]) += h;
      pre.integrate_measurement(acc, gyro, dt);
    }
    return pre;
  };
  const ImuPreintegration nominal = run(-1, 0, 0.0);
  Matrix9 linearized = Matrix9::Zero();
  const double h = 1e-6;
  const double var_a = settings.noise.acc_noise * settings.noise.acc_noise / dt;
  const double var_g = settings.noise.gyro_noise * settings.noise.gyro_noise / dt;
  for (int k = 0; k < static_cast<int>(samples.size()); ++k) {
    Eigen::Matrix<double, 9, 6> J;
    for (int c = 0; c < 6; ++c) {
      const ImuPreintegration plus = run(k, c, h), minus = run(k, c, -h);
      J.block<3, 1>(0, c) = so3_log(Matrix3(minus.delta_R().transpose() * plus.delta_R())) / (2.0 * h);
      J.block<3, 1>(3, c) = (plus.delta_v() - minus.delta_v()) / (2.0 * h);
      J.block<3, 1>(6, c) = (plus.delta_p() - minus.delta_p()) / (2.0 * h);
    }
    Vector6 q;
    q << Vector3::Constant(var_a), Vector3::Constant(var_g);
    linearized += J * q.asDiagonal() * J.transpose();
  }
  // Compare whitened (the blocks differ by orders of magnitude).
  const Eigen::LLT<Matrix9> llt(linearized);
  ASSERT_EQ(llt.info(), Eigen::Success);
  Matrix9 L = Matrix9::Identity();
  llt.matrixL().solveInPlace(L);
  const double error = (L * nominal.covariance() * L.transpose() - Matrix9::Identity()).norm() / 3.0;
  std::printf("covariance vs linearized noise propagation (finite differences): whitened relative error %.1e\n", error);
  EXPECT_LT(error, 1e-5);
}

TEST(ImuPreintegration, CovarianceMatchesMonteCarlo) {
  const SinusoidTrajectory traj;
  ImuPreintegrationSettings settings;
  settings.noise.acc_noise = 0.08;
  settings.noise.gyro_noise = 0.01;
  const double rate = 200.0, t_i = 0.31, t_j = 1.31;
  const auto clean = traj.samples(0.0, 2.0, rate, 0.0013);
  ImuPreintegration reference(settings);
  ASSERT_TRUE(reference.integrate(clean, t_i, t_j).is_ok());

  std::mt19937 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double dt = 1.0 / rate;
  const double sigma_a = settings.noise.acc_noise / std::sqrt(dt);
  const double sigma_g = settings.noise.gyro_noise / std::sqrt(dt);
  const int trials = 2000;
  Matrix9 sum = Matrix9::Zero();
  for (int n = 0; n < trials; ++n) {
    auto noisy = clean;
    for (ImuSample& s : noisy) {
      s.acc += sigma_a * Vector3(normal(rng), normal(rng), normal(rng));
      s.gyro += sigma_g * Vector3(normal(rng), normal(rng), normal(rng));
    }
    ImuPreintegration pre(settings);
    ASSERT_TRUE(pre.integrate(noisy, t_i, t_j).is_ok());
    Vector9 e;
    e.segment<3>(0) = so3_log(Matrix3(reference.delta_R().transpose() * pre.delta_R()));
    e.segment<3>(3) = pre.delta_v() - reference.delta_v();
    e.segment<3>(6) = pre.delta_p() - reference.delta_p();
    sum += e * e.transpose();
  }
  const Matrix9 monte_carlo = sum / trials;
  const Matrix9& propagated = reference.covariance();
  // Compare in the whitened space: L MC L^T should be the identity.
  const Eigen::LLT<Matrix9> llt(propagated);
  ASSERT_EQ(llt.info(), Eigen::Success);
  Matrix9 L = Matrix9::Identity();
  llt.matrixL().solveInPlace(L);
  const Matrix9 whitened = L * monte_carlo * L.transpose();
  const double whitened_error = (whitened - Matrix9::Identity()).norm() / 3.0;  // relative to |I| = 3
  double worst_std_ratio = 0.0;
  for (int k = 0; k < 9; ++k) {
    worst_std_ratio = std::max(worst_std_ratio, std::abs(std::sqrt(monte_carlo(k, k) / propagated(k, k)) - 1.0));
  }
  std::printf("covariance vs Monte Carlo (%d runs): whitened |C - I| / |I| = %.3f, worst std ratio - 1 = %.3f\n", trials,
              whitened_error, worst_std_ratio);
  EXPECT_LT(whitened_error, 0.15);
  EXPECT_LT(worst_std_ratio, 0.1);
}

}  // namespace
}  // namespace tether
