// ImuMotionPrediction against the analytic trajectory and against ImuPreintegration.
#include <tether/engine/estimator/imu_motion.hpp>
#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/lie.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <thread>

#include "synthetic_imu.hpp"

namespace tether {
namespace {

using test::rotation_error;
using test::SinusoidTrajectory;

Isometry3 analytic_relative(const SinusoidTrajectory& traj, double reference, double t) {
  return traj.state(reference).T_world_imu.inverse() * traj.state(t).T_world_imu;
}

TEST(ImuMotionPrediction, FullStateFollowsTheAnalyticTrajectory) {
  const SinusoidTrajectory traj;
  const auto samples = traj.samples(0.0, 3.0, 200.0, 0.0031);
  // State estimate at the previous frame; the sweep is the next 0.1 s, reference at its middle.
  const double state_stamp = 1.0, sweep_begin = 1.1, sweep_end = 1.2, reference = 1.15;
  ImuMotionPrediction motion;
  ASSERT_TRUE(motion.reset(samples, state_stamp, traj.state(state_stamp), {}, sweep_begin, sweep_end).is_ok());
  EXPECT_TRUE(motion.has_state());
  double worst_rotation = 0.0, worst_translation = 0.0;
  for (int n = 0; n <= 100; ++n) {
    const double t = sweep_begin + 0.001 * n;
    Isometry3 T_ref_t;
    ASSERT_TRUE(motion.relative_pose(reference, t, T_ref_t));
    const Isometry3 expected = analytic_relative(traj, reference, t);
    worst_rotation = std::max(worst_rotation, rotation_error(T_ref_t.linear(), expected.linear()));
    worst_translation = std::max(worst_translation, (T_ref_t.translation() - expected.translation()).norm());
  }
  std::printf("motion prediction over a 0.1 s sweep, 200 Hz, state 0.1 s earlier: rotation %.2e rad, translation %.2e m\n",
              worst_rotation, worst_translation);
  EXPECT_LT(worst_rotation, 1e-3);
  EXPECT_LT(worst_translation, 1e-3);

  // The same hold and steps as the preintegration: to rounding at a cell boundary (samples at
  // 1.0031 + k / 200, so a boundary at 1.1756), closely inside a cell.
  for (const double t : {1.1756, 1.1777}) {
    const double tolerance = t == 1.1756 ? 1e-12 : 1e-6;
    ImuPreintegration pre;
    ASSERT_TRUE(pre.integrate(samples, state_stamp, t).is_ok());
    const NavState predicted = pre.predict(traj.state(state_stamp), {});
    NavState at;
    ASSERT_TRUE(motion.state_at(t, at));
    EXPECT_LT(rotation_error(at.T_world_imu.linear(), predicted.T_world_imu.linear()), tolerance) << t;
    EXPECT_LT((at.T_world_imu.translation() - predicted.T_world_imu.translation()).norm(), tolerance) << t;
    EXPECT_LT((at.v_world - predicted.v_world).norm(), 1e3 * tolerance) << t;
  }
}

TEST(ImuMotionPrediction, IntegratesBackwardsFromALaterState) {
  const SinusoidTrajectory traj;
  const auto samples = traj.samples(0.0, 3.0, 200.0, 0.0031);
  // State at the end of the sweep (sources that stamp a scan at its end).
  ImuMotionPrediction motion;
  ASSERT_TRUE(motion.reset(samples, 1.2, traj.state(1.2), {}, 1.1, 1.2).is_ok());
  for (double t : {1.1, 1.1234, 1.1666, 1.2}) {
    Isometry3 T_ref_t;
    ASSERT_TRUE(motion.relative_pose(1.2, t, T_ref_t));
    const Isometry3 expected = analytic_relative(traj, 1.2, t);
    EXPECT_LT(rotation_error(T_ref_t.linear(), expected.linear()), 1e-3);
    EXPECT_LT((T_ref_t.translation() - expected.translation()).norm(), 1e-3);
  }
  // Backwards then forwards lands on the state again.
  NavState at;
  ASSERT_TRUE(motion.state_at(1.2, at));
  EXPECT_LT((at.T_world_imu.translation() - traj.position(1.2)).norm(), 1e-12);
}

TEST(ImuMotionPrediction, GyroOnlyRotatesWithoutTranslating) {
  const SinusoidTrajectory traj;
  const ImuBias bias{Vector3::Zero(), Vector3(0.01, -0.02, 0.015)};
  const auto samples = traj.samples(0.0, 3.0, 200.0, 0.0031, bias);
  ImuMotionPrediction motion;
  ASSERT_TRUE(motion.reset_gyro_only(samples, bias.gyro, 2.0, 2.1).is_ok());
  EXPECT_FALSE(motion.has_state());
  NavState unused;
  EXPECT_FALSE(motion.state_at(2.05, unused));
  for (double t : {2.0, 2.033, 2.07, 2.1}) {
    Isometry3 T_ref_t;
    ASSERT_TRUE(motion.relative_pose(2.0, t, T_ref_t));
    const Isometry3 expected = analytic_relative(traj, 2.0, t);
    EXPECT_LT(rotation_error(T_ref_t.linear(), expected.linear()), 1e-3);
    EXPECT_TRUE(T_ref_t.translation().isZero(0.0));
  }
  // Without the bias the rotation drifts by about |bias| * dt.
  ImuMotionPrediction biased;
  ASSERT_TRUE(biased.reset_gyro_only(samples, Vector3::Zero(), 2.0, 2.1).is_ok());
  Isometry3 T_b;
  ASSERT_TRUE(biased.relative_pose(2.0, 2.1, T_b));
  EXPECT_NEAR(rotation_error(T_b.linear(), analytic_relative(traj, 2.0, 2.1).linear()), bias.gyro.norm() * 0.1, 5e-4);
}

TEST(ImuMotionPrediction, ExtrapolatesOnlyAsFarAsAllowed) {
  const SinusoidTrajectory traj;
  const auto samples = traj.samples(0.0, 1.0, 100.0);  // last sample at 1.0
  ImuMotionSettings settings;
  settings.max_extrapolation = 0.05;
  ImuMotionPrediction motion(settings);
  ASSERT_TRUE(motion.reset(samples, 0.9, traj.state(0.9), {}).is_ok());
  Isometry3 T;
  EXPECT_TRUE(motion.relative_pose(0.95, 1.04, T));
  EXPECT_FALSE(motion.relative_pose(0.95, 1.06, T));
  EXPECT_FALSE(motion.relative_pose(1.06, 0.95, T));
  EXPECT_TRUE(motion.relative_pose(0.0, -0.04, T));
  EXPECT_FALSE(motion.relative_pose(0.0, -0.06, T));
  EXPECT_NEAR(motion.covered_end(), 1.05, 1e-12);
  // A state too far outside the samples is refused; the prediction is then empty.
  EXPECT_EQ(motion.reset(samples, 1.2, traj.state(1.2), {}).code(), Status::Code::kInsufficientData);
  EXPECT_FALSE(motion.relative_pose(0.5, 0.6, T));
  // Bad samples are refused.
  auto unsorted = samples;
  std::swap(unsorted[3], unsorted[4]);
  EXPECT_EQ(motion.reset_gyro_only(unsorted).code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(motion.reset_gyro_only(std::vector<ImuSample>{}).code(), Status::Code::kInsufficientData);
  EXPECT_FALSE(motion.relative_pose(0.5, 0.6, T));
  // An empty prediction answers nothing.
  ImuMotionPrediction empty;
  EXPECT_FALSE(empty.relative_pose(0.0, 0.0, T));
}

TEST(ImuMotionPrediction, RefusesToBridgeAnImuGap) {
  const SinusoidTrajectory traj;
  auto samples = traj.samples(0.0, 2.0, 100.0);
  // Drop (0.5, 0.8): sample 0.5 is held for 0.3 s.
  samples.erase(
      std::remove_if(samples.begin(), samples.end(), [](const ImuSample& s) { return s.stamp > 0.505 && s.stamp < 0.795; }),
      samples.end());
  ImuMotionSettings settings;
  settings.max_sample_gap = 0.1;
  ImuMotionPrediction motion(settings);
  ASSERT_TRUE(motion.reset(samples, 0.2, traj.state(0.2), {}).is_ok());
  Isometry3 T;
  EXPECT_TRUE(motion.relative_pose(0.3, 0.45, T));
  EXPECT_FALSE(motion.relative_pose(0.45, 0.9, T));  // across the gap
  EXPECT_FALSE(motion.relative_pose(0.6, 0.7, T));   // inside it
  EXPECT_FALSE(motion.relative_pose(0.9, 1.0, T));   // after it, but the state is before it
  ASSERT_TRUE(motion.reset_gyro_only(samples).is_ok());
  EXPECT_TRUE(motion.relative_pose(0.9, 1.0, T));  // gyro only: the gap is not in between
  EXPECT_FALSE(motion.relative_pose(0.45, 0.9, T));
}

TEST(ImuMotionPrediction, ConcurrentQueriesAgree) {
  const SinusoidTrajectory traj;
  const auto samples = traj.samples(0.0, 3.0, 200.0, 0.0031);
  ImuMotionPrediction motion;
  ASSERT_TRUE(motion.reset(samples, 1.0, traj.state(1.0), {}, 1.0, 1.1).is_ok());
  const int n = 2000;
  std::vector<Isometry3> serial(n), parallel(n);
  auto stamp = [](int i) { return 1.0 + 0.1 * i / (n - 1); };
  for (int i = 0; i < n; ++i) ASSERT_TRUE(motion.relative_pose(1.05, stamp(i), serial[i]));
  std::vector<std::thread> threads;
  for (int w = 0; w < 4; ++w) {
    threads.emplace_back([&, w] {
      for (int i = w; i < n; i += 4) {
        // Alternate references so that the per-thread cache is exercised and invalidated.
        Isometry3 other;
        motion.relative_pose(1.02, stamp(i), other);
        motion.relative_pose(1.05, stamp(i), parallel[i]);
      }
    });
  }
  for (auto& t : threads) t.join();
  for (int i = 0; i < n; ++i) EXPECT_TRUE(serial[i].isApprox(parallel[i], 1e-15));
  // A second object must not reuse the first one's cached reference.
  ImuMotionPrediction other;
  ASSERT_TRUE(other.reset_gyro_only(samples, Vector3::Zero(), 1.0, 1.1).is_ok());
  Isometry3 a, b;
  ASSERT_TRUE(motion.relative_pose(1.05, 1.08, a));
  ASSERT_TRUE(other.relative_pose(1.05, 1.08, b));
  EXPECT_TRUE(b.translation().isZero(0.0));
  EXPECT_FALSE(a.translation().isZero(1e-6));
}

}  // namespace
}  // namespace tether
