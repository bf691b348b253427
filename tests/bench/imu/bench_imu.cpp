// IMU preintegration per sample, the IMU factor's evaluation, and motion-prediction queries per
// point (deskewing a 20k-point sweep).
#include <tether/engine/estimator/imu_factor.hpp>
#include <tether/engine/estimator/imu_motion.hpp>
#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/factor/se3_manifold.hpp>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>

#include "synthetic_imu.hpp"

namespace {

using tether::test::SinusoidTrajectory;

const std::vector<tether::ImuSample>& samples_200hz() {
  static const std::vector<tether::ImuSample> samples = SinusoidTrajectory().samples(0.0, 10.0, 200.0, 0.0013);
  return samples;
}

// One step per sample: bias-corrected mean, bias Jacobians and the 9x9 covariance.
void BM_PreintegrationPerSample(benchmark::State& state) {
  const auto& samples = samples_200hz();
  tether::ImuPreintegration pre;
  std::size_t k = 0;
  for (auto _ : state) {
    if (k == samples.size()) {
      k = 0;
      pre.reset({});
    }
    pre.integrate_measurement(samples[k].acc, samples[k].gyro, 0.005);
    ++k;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PreintegrationPerSample);

// A frame interval of 0.1 s at 200 Hz from a 10 s buffer (search, checks, 21 steps).
void BM_PreintegrationFrame(benchmark::State& state) {
  const auto& samples = samples_200hz();
  double t = 1.0;
  for (auto _ : state) {
    tether::ImuPreintegration pre;
    benchmark::DoNotOptimize(pre.integrate(samples, t, t + 0.1));
    t = t > 8.0 ? 1.0 : t + 0.1;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PreintegrationFrame);

// The Ceres factor with all five Jacobians.
void BM_ImuFactorEvaluate(benchmark::State& state) {
  const SinusoidTrajectory traj;
  tether::ImuPreintegration pre;
  pre.integrate(samples_200hz(), 1.0, 1.1);
  const tether::ImuFactor factor(pre);
  double pose_i[7], pose_j[7], v_i[3] = {0.1, 0.2, 0.0}, v_j[3] = {0.1, 0.1, 0.0}, b[6] = {};
  tether::pose_to_block(traj.state(1.0).T_world_imu, pose_i);
  tether::pose_to_block(traj.state(1.1).T_world_imu, pose_j);
  const double* parameters[5] = {pose_i, v_i, b, pose_j, v_j};
  double r[9], j0[63], j1[27], j2[54], j3[63], j4[27];
  double* jacobians[5] = {j0, j1, j2, j3, j4};
  for (auto _ : state) {
    benchmark::DoNotOptimize(factor.Evaluate(parameters, r, jacobians));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ImuFactorEvaluate);

// Building the pose table for one sweep (state 0.1 s before the sweep, 1 s buffer).
void BM_MotionReset(benchmark::State& state) {
  const SinusoidTrajectory traj;
  const auto all = traj.samples(0.0, 2.0, 200.0, 0.0013);
  const tether::NavState x = traj.state(1.0);
  tether::ImuMotionPrediction motion;
  for (auto _ : state) {
    benchmark::DoNotOptimize(motion.reset(all, 1.0, x, {}, 1.1, 1.2));
  }
}
BENCHMARK(BM_MotionReset);

// relative_pose per point of a 20k-point sweep, one reference (the sweep stamp).
void BM_MotionQueryPerPoint(benchmark::State& state) {
  const SinusoidTrajectory traj;
  const auto all = traj.samples(0.0, 2.0, 200.0, 0.0013);
  tether::ImuMotionPrediction motion;
  motion.reset(all, 1.0, traj.state(1.0), {}, 1.1, 1.2);
  const bool sorted = state.range(0) != 0;
  std::vector<double> times(20000);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(1.1, 1.2);
  for (double& t : times) t = u(rng);
  if (sorted) std::sort(times.begin(), times.end());
  std::size_t k = 0;
  tether::Isometry3 T;
  for (auto _ : state) {
    benchmark::DoNotOptimize(motion.relative_pose(1.1, times[k], T));
    benchmark::DoNotOptimize(T);
    k = k + 1 == times.size() ? 0 : k + 1;
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(sorted ? "time-sorted points" : "random order");
}
BENCHMARK(BM_MotionQueryPerPoint)->Arg(1)->Arg(0);

}  // namespace

BENCHMARK_MAIN();
