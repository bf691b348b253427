// How fast each recording reader is, on a 128-beam spinning LiDAR's data: the simulated OS1-128
// (128 x 1024 at 10 Hz, ~95k points with a return a scan, 200 Hz IMU) written by `tether sim
// --format` as a dataset folder, ROS 1 bags (uncompressed, lz4) and ROS 2 MCAP files
// (uncompressed, zstd, lz4) in the ROS Ouster driver's point layout (48 bytes a point), and the
// real Ouster OS1-128 capture (low-bandwidth profile) of ../shared/data. Each benchmark configures
// its source through the module host and reads every event; counters: MB/s of the recording on
// disk, frames/s, and `realtime`: seconds of data read per second of wall time (one core), with
// the opening of the recording timed apart (`open_ms`).
//
//   build/bin/bench_readers [--benchmark_repetitions=5 --benchmark_report_aggregates_only=true]
// The recordings go to $TMPDIR/tether_bench_readers (made once, kept for later runs).
#include "common/test_data.hpp"

#include <tether/engine/host.hpp>
#include <tether/point_fields.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/source.hpp>

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace tether {
namespace {

namespace fs = std::filesystem;

const fs::path kDir = fs::temp_directory_path() / "tether_bench_readers_v2";  // v2: the Ouster driver's layout
constexpr double kSeconds = 5.0;

/// Writes the recordings once: `tether sim outdoor_01 --set sensor.type=os128` in each format, the
/// bags and MCAP files with the ROS Ouster driver's 48-byte points (what an Ouster bag holds).
bool make_recordings() {
  static const bool made = [] {
    const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
    const struct {
      const char* dir;
      const char* options;
    } formats[] = {{"folder", ""},
                   {"bag_none", "--format bag --record-set compression=none --record-set point_layout=ouster"},
                   {"bag_lz4", "--format bag --record-set compression=lz4 --record-set point_layout=ouster"},
                   {"mcap_none", "--format mcap --record-set compression=none --record-set point_layout=ouster"},
                   {"mcap_zstd", "--format mcap --record-set compression=zstd --record-set point_layout=ouster"},
                   {"mcap_lz4", "--format mcap --record-set compression=lz4 --record-set point_layout=ouster"}};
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
  double first = 0.0, last = 0.0, open_seconds = 0.0;
  for (auto _ : state) {
    // Opening (an index read, a look-ahead over the first second for the IMU's unit and the static
    // transforms, an Ouster sensor's beam table) is paid once per recording: it is timed apart,
    // so that `realtime` is the rate at which a long recording is read.
    state.PauseTiming();
    const auto opening = std::chrono::steady_clock::now();
    auto source = host.create_configured<Source>(module, Config::parse(yaml, "<bench>"));
    open_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - opening).count();
    state.ResumeTiming();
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
  state.counters["open_ms"] = 1e3 * open_seconds / static_cast<double>(state.iterations());
}

void BM_DatasetFolder(benchmark::State& state) {
  if (!make_recordings()) return state.SkipWithError("tether sim failed");
  read_all(state, "dataset", "path: " + (kDir / "folder").string() + "\n", (kDir / "folder" / "scans").string());
}

void read_recording(benchmark::State& state, const char* module, const char* dir, const char* file) {
  if (!make_recordings()) return state.SkipWithError("tether sim failed");
  const std::string path = (kDir / dir / file).string();
  read_all(state, module, "path: " + path + "\n", path);
}

void BM_RosbagUncompressed(benchmark::State& state) { read_recording(state, "rosbag", "bag_none", "outdoor_01.bag"); }
void BM_RosbagLz4(benchmark::State& state) { read_recording(state, "rosbag", "bag_lz4", "outdoor_01.bag"); }
void BM_McapUncompressed(benchmark::State& state) { read_recording(state, "rosbag2", "mcap_none", "outdoor_01.mcap"); }
void BM_McapZstd(benchmark::State& state) { read_recording(state, "rosbag2", "mcap_zstd", "outdoor_01.mcap"); }
void BM_McapLz4(benchmark::State& state) { read_recording(state, "rosbag2", "mcap_lz4", "outdoor_01.mcap"); }

const char* const kOusterCapture = "sequences/ouster_os1_128/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";

void BM_OusterPcap(benchmark::State& state) {
  const std::string pcap = testing::shared_data(kOusterCapture);
  if (!fs::exists(pcap)) return state.SkipWithError(("no " + pcap).c_str());
  read_all(state, "ouster", "pcap: " + pcap + "\n", pcap);
}

/// The 0.3 s capture is three frames: the first frame's buffers are all new memory, so reading it
/// measures the start more than the steady state. This writes it `repeats` times over, each copy
/// 0.3 s later: frame ids, column and IMU timestamps (and the pcap records' times) shifted. The
/// offsets are those of the capture's profile (RNG15_RFL8_NIR8, 128 beams): lidar payloads of 8448
/// bytes (a 32-byte header with the frame id at 2, 16 columns of 524 bytes that start with their
/// timestamp), IMU payloads of 48 bytes (three timestamps first), behind 42 bytes of Ethernet,
/// IPv4 and UDP headers.
std::string long_ouster_capture(int repeats) {
  const fs::path out = kDir / ("ouster_x" + std::to_string(repeats) + ".pcap");
  if (fs::exists(out)) return out.string();
  std::ifstream in(testing::shared_data(kOusterCapture), std::ios::binary);
  const std::string src((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string dst = src.substr(0, 24);  // the global header
  const auto add = [&](std::size_t at, std::uint64_t delta, auto type) {
    decltype(type) v;
    std::memcpy(&v, &dst[at], sizeof(v));
    v = static_cast<decltype(type)>(v + delta);
    std::memcpy(&dst[at], &v, sizeof(v));
  };
  constexpr std::uint64_t kPeriodNs = 300000000;  // three frames at 10 Hz
  for (int k = 0; k < repeats; ++k) {
    for (std::size_t at = 24; at + 16 <= src.size();) {
      std::uint32_t included = 0;
      std::memcpy(&included, &src[at + 8], 4);
      const std::size_t record = dst.size();
      dst.append(src, at, 16 + included);
      at += 16 + included;
      add(record, static_cast<std::uint64_t>(k) * kPeriodNs / 1000000000, std::uint32_t{});  // the record's seconds
      const std::size_t payload = record + 16 + 42;
      if (included == 42 + 8448) {
        add(payload + 2, static_cast<std::uint64_t>(3 * k), std::uint16_t{});
        for (int c = 0; c < 16; ++c) add(payload + 32 + 524 * static_cast<std::size_t>(c), k * kPeriodNs, std::uint64_t{});
      } else if (included == 42 + 48) {
        for (int t = 0; t < 3; ++t) add(payload + 8 * static_cast<std::size_t>(t), k * kPeriodNs, std::uint64_t{});
      }
    }
  }
  std::ofstream(out, std::ios::binary).write(dst.data(), static_cast<std::streamsize>(dst.size()));
  return out.string();
}

void BM_OusterPcapLong(benchmark::State& state) {
  const std::string capture = testing::shared_data(kOusterCapture);
  if (!fs::exists(capture)) return state.SkipWithError(("no " + capture).c_str());
  fs::create_directories(kDir);
  const std::string pcap = long_ouster_capture(30);
  const std::string metadata = (fs::path(capture).parent_path() / "OS-1-128_v2.3.0_1024x10.json").string();
  read_all(state, "ouster", "pcap: " + pcap + "\nmetadata: " + metadata + "\n", pcap);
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
BENCHMARK(BM_McapLz4)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_OusterPcap)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_OusterPcapLong)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace tether

BENCHMARK_MAIN();
