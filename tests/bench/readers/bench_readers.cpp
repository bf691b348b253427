// How fast each recording reader is, on a 128-beam spinning LiDAR's data: the simulated OS1-128
// (128 x 1024 at 10 Hz, ~95k points a scan, 200 Hz IMU) written by `tether sim --format` as a
// dataset folder, ROS 1 bags (uncompressed, lz4) and ROS 2 MCAP files (uncompressed, zstd), and the
// real Ouster OS1-128 capture (low-bandwidth profile) of ../shared/data. Each benchmark configures
// its source through the module host and reads every event; counters: MB/s of the recording on
// disk, frames/s, and `realtime`: seconds of data read per second of wall time (one core).
//
//   build/bin/bench_readers [--benchmark_repetitions=5 --benchmark_report_aggregates_only=true]
// The recordings go to $TMPDIR/tether_bench_readers (made once, kept for later runs).
#include "common/test_data.hpp"

#include <tether/host.hpp>
#include <tether/point_fields.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/source.hpp>

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

namespace tether {
namespace {

namespace fs = std::filesystem;

const fs::path kDir = fs::temp_directory_path() / "tether_bench_readers";
constexpr double kSeconds = 5.0;

/// Writes the recordings once: `tether sim outdoor_01 --set sensor.type=os128` in each format.
bool make_recordings() {
  static const bool made = [] {
    const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
    const struct {
      const char* dir;
      const char* options;
    } formats[] = {{"folder", ""},
                   {"bag_none", "--format bag --record-set compression=none"},
                   {"bag_lz4", "--format bag --record-set compression=lz4"},
                   {"mcap_none", "--format mcap --record-set compression=none"},
                   {"mcap_zstd", "--format mcap --record-set compression=zstd"}};
    for (const auto& f : formats) {
      if (fs::exists(kDir / f.dir / "scenario.yaml")) continue;
      const std::string cmd = tether + " sim outdoor_01 --set sensor.type=os128 --duration " + std::to_string(kSeconds) +
                              " --no-progress " + f.options + " --out " + (kDir / f.dir).string() + " > /dev/null 2>&1";
      if (std::system(cmd.c_str()) != 0) return false;
    }
    return true;
  }();
  return made;
}

void read_all(benchmark::State& state, const std::string& module, const std::string& yaml, const std::string& file) {
  ModuleHost host;
  std::size_t scans = 0;
  double first = 0.0, last = 0.0;
  for (auto _ : state) {
    auto source = host.create_configured<Source>(module, Config::parse(yaml, "<bench>"));
    if (!source) {
      state.SkipWithError(source.status().message().c_str());
      return;
    }
    scans = 0;
    bool any = false;
    for (Event e; (*source)->next(e);) {
      scans += std::holds_alternative<Scan>(e);
      last = stamp_of(e);
      if (!any) first = last;
      any = true;
      benchmark::DoNotOptimize(e);
    }
  }
  const double bytes = static_cast<double>(file_size(file));
  state.counters["MB/s"] = benchmark::Counter(bytes / 1e6, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(scans), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["realtime"] = benchmark::Counter(last - first, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["frames"] = static_cast<double>(scans);
}

void BM_DatasetFolder(benchmark::State& state) {
  if (!make_recordings()) return state.SkipWithError("tether sim failed");
  read_all(state, "dataset", "path: " + (kDir / "folder").string() + "\n", (kDir / "folder" / "scans").string());
}

void BM_RosbagUncompressed(benchmark::State& state) {
  if (!make_recordings()) return state.SkipWithError("tether sim failed");
  const std::string bag = (kDir / "bag_none" / "outdoor_01.bag").string();
  read_all(state, "rosbag", "path: " + bag + "\n", bag);
}

void BM_RosbagLz4(benchmark::State& state) {
  if (!make_recordings()) return state.SkipWithError("tether sim failed");
  const std::string bag = (kDir / "bag_lz4" / "outdoor_01.bag").string();
  read_all(state, "rosbag", "path: " + bag + "\n", bag);
}

void BM_McapUncompressed(benchmark::State& state) {
  if (!make_recordings()) return state.SkipWithError("tether sim failed");
  const std::string mcap = (kDir / "mcap_none" / "outdoor_01.mcap").string();
  read_all(state, "rosbag2", "path: " + mcap + "\n", mcap);
}

void BM_McapZstd(benchmark::State& state) {
  if (!make_recordings()) return state.SkipWithError("tether sim failed");
  const std::string mcap = (kDir / "mcap_zstd" / "outdoor_01.mcap").string();
  read_all(state, "rosbag2", "path: " + mcap + "\n", mcap);
}

void BM_OusterPcap(benchmark::State& state) {
  const std::string pcap = testing::shared_data("sequences/ouster_os1_128/OS-1-128_v2.3.0_1024x10_lb_n3.pcap");
  if (!fs::exists(pcap)) return state.SkipWithError(("no " + pcap).c_str());
  read_all(state, "ouster", "pcap: " + pcap + "\n", pcap);
}

/// decode_packed_cloud alone, on one scan in the ROS Ouster driver's layout (128 x 1024 points of
/// 48 bytes: x y z intensity float32, t uint32 ns, reflectivity ring ambient uint16, range uint32),
/// a tenth of the points without a return (NaN, as organized clouds mark them).
void BM_DecodeOusterLayout(benchmark::State& state) {
  PackedCloud packed;
  packed.height = 128;
  packed.width = 1024;
  packed.point_step = 48;
  packed.row_step = packed.width * packed.point_step;
  using F = PointFieldSpec;
  packed.fields = {{"x", 0, F::kFloat32, 1},         {"y", 4, F::kFloat32, 1},      {"z", 8, F::kFloat32, 1},
                   {"intensity", 16, F::kFloat32, 1}, {"t", 20, F::kUint32, 1},      {"reflectivity", 24, F::kUint16, 1},
                   {"ring", 26, F::kUint16, 1},      {"ambient", 28, F::kUint16, 1}, {"range", 32, F::kUint32, 1}};
  std::vector<std::uint8_t> bytes(std::size_t{packed.row_step} * packed.height);
  for (std::uint32_t row = 0; row < packed.height; ++row) {
    for (std::uint32_t col = 0; col < packed.width; ++col) {
      std::uint8_t* p = bytes.data() + std::size_t{row} * packed.row_step + std::size_t{col} * packed.point_step;
      const bool none = (row * 7 + col) % 10 == 0;
      const float xyz[3] = {none ? NAN : 0.01f * col, none ? NAN : 0.02f * row, none ? NAN : 1.0f};
      const float intensity = 0.5f * row;
      const std::uint32_t t = col * 97656u;
      const std::uint16_t ring = static_cast<std::uint16_t>(row);
      std::memcpy(p, xyz, 12);
      std::memcpy(p + 16, &intensity, 4);
      std::memcpy(p + 20, &t, 4);
      std::memcpy(p + 26, &ring, 2);
    }
  }
  packed.data = bytes.data();
  packed.data_size = bytes.size();
  std::size_t dropped = 0;
  for (auto _ : state) {
    PointCloud cloud;
    if (Status s = decode_packed_cloud(packed, {}, "bench", cloud, dropped); !s) return state.SkipWithError(s.message().c_str());
    benchmark::DoNotOptimize(cloud.points.data());
  }
  state.counters["Mpoints/s"] =
      benchmark::Counter(1e-6 * packed.width * packed.height, benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_DecodeOusterLayout)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DatasetFolder)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RosbagUncompressed)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RosbagLz4)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_McapUncompressed)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_McapZstd)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_OusterPcap)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace tether

BENCHMARK_MAIN();
