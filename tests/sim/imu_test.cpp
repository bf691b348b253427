// The IMU is derived analytically from the ground-truth spline: integrating a noise-free IMU
// must give the trajectory back, up to the integrator's own error.
#include "test_util.hpp"

#include <tether/lie.hpp>

#include <cmath>

namespace tether::sim {
namespace {

using testing::simulator_from;

// A minute of hand-held walking on the uneven campus, with turns and a quick-motion stretch.
const char* kWalk = R"(
name: imu_walk
seed: 5
world: campus
sensor: { type: mid360, points_per_frame: 400 }
imu: { noise: false, rate: 200 }
trajectory:
  start: [20, 10, 0]
  speed: 1.4
  idle_start: 2
  waypoints: [[60, 10], [90, 12], [90, 60]]
challenges:
  - { type: quick_motion, start: 20, end: 35 }
duration: 62
)";

struct Drift {
  double position = 0.0;   ///< [m] max over the run
  double rotation = 0.0;   ///< [rad] max over the run
  double travelled = 0.0;  ///< [m] straight-line distance from the start after 60 s
};

// Plain numerical integration of a noise-free IMU at `rate`: trapezoidal rule, nothing else.
Drift integrate(double rate) {
  std::string text = kWalk;
  text.replace(text.find("rate: 200"), 9, "rate: " + std::to_string(static_cast<int>(rate)));
  auto sim = simulator_from(text);
  if (!sim) return {};
  const SplineTrajectory& traj = sim->trajectory();
  ImuGenerator imu(sim->scenario(), traj);
  const Vector3 g(0.0, 0.0, -sim->scenario().imu.gravity);
  const Kinematics k0 = traj.kinematics(0.0);
  Eigen::Quaterniond q = k0.q_world_imu;
  Vector3 p = k0.p_world, v = k0.v_world;
  ImuSample prev = imu.next(0.0, 0.0);
  Drift drift;
  const double dt = 1.0 / rate;
  const std::size_t n = static_cast<std::size_t>(std::lround(60.0 * rate));
  for (std::size_t j = 1; j <= n; ++j) {
    const double t = static_cast<double>(j) * dt;
    const ImuSample cur = imu.next(t, t);
    const Vector3 a0 = q * prev.acc + g;
    const Eigen::Quaterniond q1 = (q * so3_exp(Vector3(0.5 * (prev.gyro + cur.gyro) * dt))).normalized();
    const Vector3 a1 = q1 * cur.acc + g;
    p += v * dt + (2.0 * a0 + a1) * (dt * dt / 6.0);
    v += 0.5 * (a0 + a1) * dt;
    q = q1;
    prev = cur;
    const Kinematics truth = traj.kinematics(t);
    drift.position = std::max(drift.position, (p - truth.p_world).norm());
    drift.rotation = std::max(drift.rotation, so3_log(Eigen::Quaterniond(truth.q_world_imu.conjugate() * q)).norm());
  }
  drift.travelled = (traj.kinematics(60.0).p_world - k0.p_world).norm();
  return drift;
}

TEST(SimImu, NoiseFreeIntegrationReproducesTheTrajectoryOver60s) {
  const Drift d200 = integrate(200.0);
  std::printf("noise-free IMU at 200 Hz, trapezoidal integration over 60 s (%.0f m from the start): drift %.4f m, %.5f deg\n",
              d200.travelled, d200.position, d200.rotation * 180.0 / M_PI);
  EXPECT_GT(d200.travelled, 50.0);
  EXPECT_LT(d200.position, 0.15);
  EXPECT_LT(d200.rotation, 0.01 * M_PI / 180.0);
  // The drift is the integrator's truncation error, not an inconsistency of the IMU with the
  // ground truth: it shrinks with the square of the step.
  const Drift d1000 = integrate(1000.0);
  std::printf("noise-free IMU at 1000 Hz: drift %.5f m, %.6f deg\n", d1000.position, d1000.rotation * 180.0 / M_PI);
  EXPECT_LT(d1000.position, d200.position / 10.0);
}

TEST(SimImu, AnalyticRatesMatchFiniteDifferencesOfThePose) {
  auto sim = simulator_from(kWalk);
  ASSERT_TRUE(sim);
  const SplineTrajectory& traj = sim->trajectory();
  const double h = 1e-4;
  for (double t = 1.0; t < 60.0; t += 0.737) {
    const Kinematics k = traj.kinematics(t);
    Eigen::Quaterniond q_minus, q_plus, q_mid;
    Vector3 pa, pb, pc;
    traj.pose(t - h, q_minus, pa);
    traj.pose(t + h, q_plus, pb);
    traj.pose(t, q_mid, pc);
    const Vector3 omega_fd = so3_log(Eigen::Quaterniond(q_minus.conjugate() * q_plus)) / (2.0 * h);
    const Vector3 v_fd = (pb - pa) / (2.0 * h);
    const Vector3 a_fd = (pb - 2.0 * pc + pa) / (h * h);
    EXPECT_LT((omega_fd - k.omega_imu).norm(), 1e-5) << "t = " << t;
    EXPECT_LT((v_fd - k.v_world).norm(), 1e-6) << "t = " << t;
    EXPECT_LT((a_fd - k.a_world).norm(), 1e-3) << "t = " << t;
  }
}

TEST(SimImu, AtRestTheAccelerometerFeelsGravityAndNoiseHasTheConfiguredDensity) {
  auto sim = simulator_from(R"(
name: imu_rest
seed: 9
world: indoor
sensor: kinect
imu: { rate: 200, acc_noise: 0.02, gyro_noise: 0.002, acc_bias_rw: 0, gyro_bias_rw: 0,
       acc_bias: [0.1, -0.2, 0.3], gyro_bias: [0.01, 0.02, -0.03] }
trajectory: { start: [3, 6, 0], sway: 0 }
duration: 40
)");
  ASSERT_TRUE(sim);
  ImuGenerator imu(sim->scenario(), sim->trajectory());
  Vector3 mean_acc = Vector3::Zero(), mean_gyro = Vector3::Zero(), sq_acc = Vector3::Zero();
  const int n = 8000;
  for (int j = 0; j < n; ++j) {
    const ImuSample s = imu.next(j / 200.0, j / 200.0);
    mean_acc += s.acc / n;
    mean_gyro += s.gyro / n;
    sq_acc += s.acc.cwiseProduct(s.acc) / n;
  }
  EXPECT_NEAR(mean_acc.x(), 0.1, 0.005);
  EXPECT_NEAR(mean_acc.y(), -0.2, 0.005);
  EXPECT_NEAR(mean_acc.z(), 9.80665 + 0.3, 0.005);
  EXPECT_NEAR(mean_gyro.z(), -0.03, 0.0005);
  // White noise density 0.02 m/s^2/sqrt(Hz) at 200 Hz: sigma = 0.02 * sqrt(200) = 0.283 m/s^2.
  const double sigma_x = std::sqrt(sq_acc.x() - mean_acc.x() * mean_acc.x());
  EXPECT_NEAR(sigma_x, 0.02 * std::sqrt(200.0), 0.02);
}

TEST(SimImu, SaturationClampsTheReadings) {
  auto sim = simulator_from(R"(
name: imu_saturated
world: indoor
sensor: kinect
imu: { noise: false, acc_range: 5.0, gyro_range: 0.5 }
trajectory: { start: [3, 6, 0] }
duration: 5
)");
  ASSERT_TRUE(sim);
  ImuGenerator imu(sim->scenario(), sim->trajectory());
  const ImuSample s = imu.next(1.0, 1.0);
  EXPECT_DOUBLE_EQ(s.acc.z(), 5.0);
}

}  // namespace
}  // namespace tether::sim
