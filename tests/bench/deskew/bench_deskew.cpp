// preprocess/deskew: time per 20k-point sweep, with the IMU motion prediction that the pipeline
// uses, for the pose-table steps and for exact per-point queries; 120k points (an OS1-128 frame)
// on one and two threads (the module uses threads from 100k points).
//
//   build/bin/bench_deskew --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <tether/engine/estimator/imu_motion.hpp>

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <iostream>
#include <map>

#include "deskew_fixture.hpp"
#include "synthetic_scan.hpp"

namespace {

using namespace tether;

constexpr double kStamp = 1000.3;

const test::SyntheticSweep& sweep(std::size_t n) {
  static std::map<std::size_t, test::SyntheticSweep> cache;
  auto it = cache.find(n);
  if (it == cache.end()) it = cache.emplace(n, test::make_sweep(test::ShakeTrajectory{}, kStamp, n)).first;
  return it->second;
}

// Args: {points, time step in us (0 = exact queries), threads}
void BM_deskew(benchmark::State& state) {
  const test::ShakeTrajectory trajectory;
  const auto& input = sweep(static_cast<std::size_t>(state.range(0)));
  const auto samples = trajectory.imu(kStamp - 0.5, kStamp + 0.5, 200.0, 0.0013);
  ImuMotionPrediction motion;
  if (!motion.reset(samples, kStamp - 0.1, trajectory.state(kStamp - 0.1), {}, kStamp, kStamp + 0.1)) {
    state.SkipWithError("motion reset failed");
    return;
  }
  const double step = static_cast<double>(state.range(1)) * 1e-6;
  auto deskew = test::make_deskew("time_step: " + std::to_string(step), static_cast<int>(state.range(2)));
  if (!deskew) {
    std::cerr << "cannot load preprocess/deskew\n";
    std::exit(1);
  }
  PreprocessContext context;
  context.motion = &motion;
  PointCloud cloud;
  for (auto _ : state) {
    state.PauseTiming();
    cloud = input.cloud;
    state.ResumeTiming();
    if (!deskew->process(cloud, context)) state.SkipWithError("process failed");
    benchmark::DoNotOptimize(cloud.points.data());
  }
  state.counters["points"] = static_cast<double>(input.cloud.size());
  state.SetLabel(step > 0.0 ? "table step " + std::to_string(state.range(1)) + " us" : "exact per point");
}

BENCHMARK(BM_deskew)
    ->Args({20000, 100, 1})
    ->Args({20000, 500, 1})
    ->Args({20000, 0, 1})
    ->Args({120000, 100, 1})
    ->Args({120000, 100, 2})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime();

}  // namespace

BENCHMARK_MAIN();
