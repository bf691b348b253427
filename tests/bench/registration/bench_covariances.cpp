// The VGICP source model's cost, stage by stage: kd-tree build, k-NN queries, and the whole
// per-point covariance estimation (k-NN + moments + regularization), on a real KITTI 00 scan
// downsampled at 0.25 m (about the point count of a 20k-point MID-360 frame after its voxel grid).
#include "../../registration/conformance/test_scenes.hpp"

#include "covariance.hpp"
#include "kdtree.hpp"

#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {

using tether::vgicp::KdTree;

const std::vector<Eigen::Vector3f>& scan() {
  static const std::vector<Eigen::Vector3f> points = [] {
    auto frame = tether::testing::load_kitti_frame(0, 0.25);
    if (!frame) {
      std::fprintf(stderr, "%s\n", frame.status().to_string().c_str());
      std::exit(1);
    }
    return frame->points;
  }();
  return points;
}

void BM_KdTreeBuild(benchmark::State& state) {
  const auto& points = scan();
  const int threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    KdTree<float> tree(points, 12, threads);
    benchmark::DoNotOptimize(tree.size());
  }
  state.counters["points"] = static_cast<double>(points.size());
}

void BM_KnnAllPoints(benchmark::State& state) {
  const auto& points = scan();
  const int k = static_cast<int>(state.range(0));
  const KdTree<float> tree(points, static_cast<int>(state.range(1)));
  std::uint32_t indices[64];
  float sq_dists[64];
  for (auto _ : state) {
    std::uint32_t checksum = 0;
    for (std::size_t i = 0; i < tree.size(); ++i) {
      tree.knn(tree.point_at(i), k, indices, sq_dists);
      checksum += indices[k - 1];
    }
    benchmark::DoNotOptimize(checksum);
  }
  state.counters["points"] = static_cast<double>(points.size());
}

void BM_EstimateCovariances(benchmark::State& state) {
  const auto& points = scan();
  const int threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto covs = tether::vgicp::estimate_covariances(points, 10, tether::vgicp::Regularization::kPlane, 1e-3, threads);
    benchmark::DoNotOptimize(covs.data());
  }
  state.counters["points"] = static_cast<double>(points.size());
}

}  // namespace

BENCHMARK(BM_KdTreeBuild)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KnnAllPoints)->ArgsProduct({{10, 20}, {12}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EstimateCovariances)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
