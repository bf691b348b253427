// preprocess/voxel_grid against pcl::VoxelGrid on the same real clouds.
//
//   build/bin/bench_voxel_grid --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <tether/engine/host.hpp>
#include <tether/io.hpp>
#include <tether/preprocessor.hpp>

#include <benchmark/benchmark.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>

#include <cstdlib>
#include <iostream>
#include <map>

namespace {

const std::string kData = TETHER_SHARED_DATA_DIR;

const tether::PointCloud& cloud(const std::string& name) {
  static std::map<std::string, tether::PointCloud> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    const std::string path =
        name == "ouster" ? kData + "/sequences/ouster_os1_128/frame_0.pcd" : kData + "/registration/kitti00/000000.bin";
    auto read = tether::read_point_cloud(path);
    if (!read) {
      std::cerr << read.status().message() << "\n";
      std::exit(1);
    }
    it = cache.emplace(name, std::move(*read)).first;
  }
  return it->second;
}

std::shared_ptr<tether::Preprocessor> make_grid(double leaf) {
  tether::ModuleHost host;
  auto info = host.find(tether::ModuleKind::kPreprocess, "voxel_grid");
  auto grid = host.create<tether::Preprocessor>("voxel_grid");
  if (!info || !grid) {
    std::cerr << "cannot load preprocess/voxel_grid\n";
    std::exit(1);
  }
  tether::Config params = tether::Config::parse("leaf: " + std::to_string(leaf));
  if (!(*grid)->configure(tether::with_defaults(params, info->params), {})) std::exit(1);
  return *grid;
}

const char* kNames[] = {"ouster", "kitti"};

void BM_tether_voxel_grid(benchmark::State& state) {
  const tether::PointCloud& input = cloud(kNames[state.range(0)]);
  const double leaf = static_cast<double>(state.range(1)) / 100.0;
  auto grid = make_grid(leaf);
  std::size_t out = 0;
  for (auto _ : state) {
    tether::PointCloud c;
    c.points = input.points;  // same input as PCL: positions only
    if (!grid->process(c, {})) state.SkipWithError("process failed");
    out = c.size();
    benchmark::DoNotOptimize(c.points.data());
  }
  state.counters["points_in"] = static_cast<double>(input.size());
  state.counters["points_out"] = static_cast<double>(out);
  state.SetLabel(std::string(kNames[state.range(0)]) + " leaf " + std::to_string(leaf).substr(0, 4));
}

void BM_pcl_voxel_grid(benchmark::State& state) {
  const tether::PointCloud& input = cloud(kNames[state.range(0)]);
  const float leaf = static_cast<float>(state.range(1)) / 100.0f;
  pcl::PointCloud<pcl::PointXYZ>::Ptr pcl_cloud(new pcl::PointCloud<pcl::PointXYZ>);
  pcl_cloud->reserve(input.size());
  for (const auto& p : input.points) pcl_cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  pcl::VoxelGrid<pcl::PointXYZ> filter;
  filter.setLeafSize(leaf, leaf, leaf);
  std::size_t out = 0;
  for (auto _ : state) {
    pcl::PointCloud<pcl::PointXYZ> filtered;
    filter.setInputCloud(pcl_cloud);
    filter.filter(filtered);
    out = filtered.size();
    benchmark::DoNotOptimize(filtered.points.data());
  }
  state.counters["points_in"] = static_cast<double>(input.size());
  state.counters["points_out"] = static_cast<double>(out);
  state.SetLabel(std::string(kNames[state.range(0)]) + " leaf " + std::to_string(leaf).substr(0, 4));
}

// Args: {cloud (0 ouster, 1 kitti), leaf in cm}
BENCHMARK(BM_tether_voxel_grid)->ArgsProduct({{0, 1}, {10, 25, 50}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_pcl_voxel_grid)->ArgsProduct({{0, 1}, {10, 25, 50}})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
