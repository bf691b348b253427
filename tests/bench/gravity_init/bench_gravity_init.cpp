// The whole gravity initialization on 2 threads: 21 preprocessed frames (2.0 s) and their IMU
// through GravityInitializer (deskew, scan-to-model odometry, the batch problem), per scenario.
// Scans are simulated and preprocessed once, outside the timing. Compare with the paper's 2.0 s.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <tether/engine/estimator/gravity_init.hpp>
#include <tether/engine/host.hpp>
#include <tether/params.hpp>
#include <tether/preprocessor.hpp>

#include "scenario.hpp"
#include "simulator.hpp"

namespace {

using namespace tether;

template <typename Interface>
std::shared_ptr<Interface> make_module(const std::string& name, const std::string& yaml) {
  ModuleHost host;
  auto info = host.find(KindOf<Interface>::value, name);
  auto object = host.create<Interface>(name);
  if (!info || !object) return nullptr;
  ModuleContext context;
  context.instance_name = name;
  context.num_threads = 2;
  if (!(*object)->configure(with_defaults(Config::parse(yaml, "bench.yaml"), info->params), context)) return nullptr;
  return *object;
}

/// One window of data, in stamp order: IMU samples and frames (points in the IMU frame, preprocessed).
struct Window {
  std::shared_ptr<RegistrationBackend> backend;
  std::vector<std::pair<double, std::variant<ImuSample, PointCloud>>> events;
  GravityInitSettings settings;
  std::size_t points = 0, frames = 0;
};

const Window& window(const std::string& name, double start) {
  static std::map<std::string, Window> cache;
  const std::string key = name + std::to_string(start);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  Window& w = cache[key];
  const sim::Scenario spec =
      sim::parse_scenario(Config::load_file(std::string(TETHER_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml"));
  auto created = sim::Simulator::create(spec, 2);
  if (!created) return w;
  const sim::Simulator& sim = **created;
  const bool indoor = spec.world.type == "indoor";
  w.backend = make_module<RegistrationBackend>("vgicp", indoor ? "resolution: 0.3" : "resolution: 1.0");
  auto crop =
      make_module<Preprocessor>("crop", indoor ? "{min_range: 0.3, max_range: 6.0}" : "{min_range: 1.0, max_range: 40.0}");
  auto voxel = make_module<Preprocessor>("voxel_grid", indoor ? "leaf: 0.08" : "leaf: 0.25");
  if (!w.backend || !crop || !voxel) return w;
  w.settings.imu.acc_noise = spec.imu.acc_noise;
  w.settings.imu.gyro_noise = spec.imu.gyro_noise;
  w.settings.num_threads = 2;
  const double rate = spec.sensor.rate;
  const std::size_t k0 = static_cast<std::size_t>(std::lround(start * rate));
  const std::size_t k1 = k0 + static_cast<std::size_t>(std::lround(w.settings.window * rate));
  sim::ImuGenerator generator(sim.scenario(), sim.trajectory());
  const double t_end = static_cast<double>(sim.scan_offset_ns(k1 + 1)) * 1e-9 + 0.01;
  const double t_begin = static_cast<double>(sim.scan_offset_ns(k0)) * 1e-9 - 0.5;
  for (std::size_t j = 0; static_cast<double>(sim.imu_offset_ns(j)) * 1e-9 <= t_end; ++j) {
    const double t = static_cast<double>(sim.imu_offset_ns(j)) * 1e-9;
    const ImuSample s = generator.next(t, sim.stamp(sim.imu_offset_ns(j)));
    if (t >= t_begin) w.events.emplace_back(s.stamp, s);
  }
  for (std::size_t k = k0; k <= k1; ++k) {
    PointCloud cloud;
    sim.make_scan(k, cloud);
    for (auto& p : cloud.points) p = (sim.scenario().T_imu_lidar * p.cast<double>()).cast<float>();
    (void)crop->process(cloud, PreprocessContext{});
    (void)voxel->process(cloud, PreprocessContext{});
    w.points += cloud.size();
    ++w.frames;
    // After the IMU samples of the same stamp, as a source emits them.
    w.events.emplace_back(cloud.stamp + 1e-9, std::move(cloud));
  }
  std::stable_sort(w.events.begin(), w.events.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return w;
}

void BM_GravityInit(benchmark::State& state, const std::string& name, double start) {
  const Window& w = window(name, start);
  if (!w.backend) {
    state.SkipWithError("setup failed (modules or scenario)");
    return;
  }
  double gravity_deg = 0.0;
  for (auto _ : state) {
    GravityInitializer init(w.settings, *w.backend);
    for (const auto& [stamp, event] : w.events) {
      if (const auto* s = std::get_if<ImuSample>(&event)) {
        init.add_imu(*s);
      } else {
        (void)init.add_frame(std::get<PointCloud>(event));
      }
    }
    auto result = init.estimate();
    if (!result) {
      state.SkipWithError(result.status().message().c_str());
      return;
    }
    gravity_deg = result->gravity_correction_deg;
    benchmark::DoNotOptimize(result->T_world_imu);
  }
  state.counters["frames"] = static_cast<double>(w.frames);
  state.counters["points_per_frame"] = w.frames ? static_cast<double>(w.points) / static_cast<double>(w.frames) : 0.0;
  state.counters["eq11_correction_deg"] = gravity_deg;
}

const bool registered = [] {
  for (const auto& [name, start] : std::vector<std::pair<std::string, double>>{
           {"indoor_easy", 6.0}, {"indoor_hard", 100.0}, {"outdoor_01", 8.0}, {"outdoor_02", 20.0}}) {
    benchmark::RegisterBenchmark(("BM_GravityInit/" + name).c_str(), BM_GravityInit, name, start)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(3)
        ->UseRealTime();
  }
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
