// How fast the simulator makes data, per shipped scenario: setup (world, route, prior map) and
// then seconds of data (scans, IMU samples, reference poses) per second of wall time. Frames are
// drawn from all along the route, so that every region of the scenario counts.
//   sim_bench [--benchmark_filter=outdoor_01]
#include "scenario.hpp"
#include "simulator.hpp"

#include <tether/config.hpp>
#include <tether/dataset_writer.hpp>

#include <benchmark/benchmark.h>

#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <thread>

namespace {

using namespace tether;
using namespace tether::sim;

const char* const kScenarios[] = {"indoor_easy", "indoor_hard", "outdoor_01", "outdoor_02"};

// CPU time of the whole process (all threads) [s]: on a shared machine, wall time says more about
// the neighbours than about the simulator.
double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

int threads() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

Scenario load(const std::string& name) {
  return parse_scenario(Config::load_file(std::string(TETHER_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml"));
}

Simulator& simulator(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Simulator>> cache;
  auto& sim = cache[name];
  if (!sim) sim = std::move(Simulator::create(load(name), threads()).value());
  return *sim;
}

void BM_Setup(benchmark::State& state, std::string name) {
  const Scenario scenario = load(name);
  std::size_t map_points = 0;
  for (auto _ : state) {
    auto sim = Simulator::create(scenario, threads());
    const PointCloud map = sim.value()->make_map();
    map_points = map.size();
    benchmark::DoNotOptimize(map_points);
  }
  state.counters["map_points"] = static_cast<double>(map_points);
}

// One iteration = one second of data: rate scans, 200 IMU samples, rate reference poses.
void BM_Generate(benchmark::State& state, std::string name) {
  Simulator& sim = simulator(name);
  const std::size_t per_second = static_cast<std::size_t>(sim.scenario().sensor.rate);
  const std::size_t imu_per_second = static_cast<std::size_t>(sim.scenario().imu.rate);
  std::size_t second = 0, points = 0, scans = 0;
  const std::size_t seconds = std::max<std::size_t>(1, sim.num_scans() / per_second);
  PointCloud cloud;
  const double cpu_start = process_cpu_seconds();
  for (auto _ : state) {
    // Walk the route with a stride that visits every part of it over the iterations.
    const std::size_t s = (second * 37) % seconds;
    ++second;
    ImuGenerator imu(sim.scenario(), sim.trajectory());
    for (std::size_t j = 0; j < imu_per_second; ++j) {
      const double t = static_cast<double>(s) + static_cast<double>(j) / static_cast<double>(imu_per_second);
      benchmark::DoNotOptimize(imu.next(t, t));
    }
    for (std::size_t k = s * per_second; k < (s + 1) * per_second && k < sim.num_scans(); ++k) {
      sim.make_scan(k, cloud);
      benchmark::DoNotOptimize(sim.reference(k));
      points += cloud.size();
      ++scans;
    }
  }
  state.counters["x_real_time"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["points_per_frame"] = scans ? static_cast<double>(points) / static_cast<double>(scans) : 0.0;
  // Seconds of data per CPU second: what one free core makes; two free cores make about twice that.
  const double cpu = process_cpu_seconds() - cpu_start;
  state.counters["x_real_time_per_core"] = cpu > 0.0 ? static_cast<double>(state.iterations()) / cpu : 0.0;
  state.counters["duration_s"] = sim.duration();
}

// The same, written as a dataset (binary PCD per scan, CSV, TUM) as `tether sim` does.
void BM_GenerateAndWrite(benchmark::State& state, std::string name) {
  Simulator& sim = simulator(name);
  const std::string dir = (std::filesystem::temp_directory_path() / ("tether_sim_bench_" + name)).string();
  DatasetWriter writer;
  if (!writer.open(dir, {})) {
    state.SkipWithError("cannot open the dataset folder");
    return;
  }
  const std::size_t per_second = static_cast<std::size_t>(sim.scenario().sensor.rate);
  const std::size_t seconds = std::max<std::size_t>(1, sim.num_scans() / per_second);
  std::size_t second = 0;
  for (auto _ : state) {
    const std::size_t s = (second * 37) % seconds;
    ++second;
    ImuGenerator imu(sim.scenario(), sim.trajectory());
    for (std::size_t k = s * per_second; k < (s + 1) * per_second && k < sim.num_scans(); ++k) {
      for (std::size_t j = 0; j < 20; ++j) {
        const double t = static_cast<double>(k) / static_cast<double>(per_second) + 0.005 * static_cast<double>(j);
        writer.write(imu.next(t, t + 1e6 * static_cast<double>(second)));
      }
      auto cloud = std::make_shared<PointCloud>();
      sim.make_scan(k, *cloud);
      cloud->stamp += 1e6 * static_cast<double>(second) + 0.1;
      writer.write(Scan{k, cloud});
    }
  }
  writer.close();
  std::filesystem::remove_all(dir);
  state.counters["x_real_time"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

const bool registered = [] {
  for (const char* name : kScenarios) {
    benchmark::RegisterBenchmark((std::string("setup/") + name).c_str(), BM_Setup, std::string(name))
        ->Unit(benchmark::kMillisecond)
        ->Iterations(2)
        ->UseRealTime();
    benchmark::RegisterBenchmark((std::string("generate/") + name).c_str(), BM_Generate, std::string(name))
        ->Unit(benchmark::kMillisecond)
        ->MinTime(3.0)
        ->UseRealTime();
  }
  benchmark::RegisterBenchmark("generate_and_write/outdoor_01", BM_GenerateAndWrite, std::string("outdoor_01"))
      ->Unit(benchmark::kMillisecond)
      ->MinTime(3.0)
      ->UseRealTime();
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
