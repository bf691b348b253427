// The simulator through the module host: same seed -> same bytes; the written dataset read back by
// the `dataset` source gives the same events, bit for bit; `tether sim` end to end.
#include "rng.hpp"
#include "test_util.hpp"

#include <tether/dataset_writer.hpp>
#include <tether/engine/eval.hpp>
#include <tether/engine/host.hpp>
#include <tether/io.hpp>
#include <tether/params.hpp>
#include <tether/source.hpp>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>

namespace tether::sim {
namespace {

namespace fs = std::filesystem;

// Short, but with every channel and an empty scan: a MID-360 (intensity) and a VLP-16 (rings).
std::string scenario_text(const std::string& model) {
  // Fewer rays than the real sensors: every code path, a fraction of the time (sanitizer builds).
  const std::string sensor = model == "mid360"   ? "{ type: mid360, points_per_frame: 4000 }"
                             : model == "vlp16"  ? "{ type: vlp16, columns: 360 }"
                             : model == "kinect" ? "{ type: kinect, columns: 64, rows: 56 }"
                                                 : model;
  return R"(name: roundtrip
seed: 21
start_stamp: 1700000000.25
world: indoor
sensor: )" +
         sensor + R"(
map: { spacing: 0.3 }
trajectory: { start: [3, 6.2, 0], speed: 1.0, idle_start: 0.3, waypoints: [[9, 6.2]] }
challenges: [ { type: blackout, start: 0.6, end: 0.85 }, { type: shaking, start: 1.0, end: 2.0 } ]
duration: 2.5
)";
}

Result<std::shared_ptr<Source>> make_source(const std::string& module, const Config& given, int threads, const std::string& out) {
  ModuleHost host;
  auto info = host.find(ModuleKind::kSource, module);
  if (!info) return info.status();
  auto source = host.create<Source>(module);
  if (!source) return source.status();
  ModuleContext context;
  context.num_threads = threads;
  context.output_dir = out;
  context.instance_name = "source";
  Status status = (*source)->configure(with_defaults(given, info->params), context);
  if (!status) return status;
  return source;
}

std::vector<Event> drain(Source& source) {
  std::vector<Event> events;
  Event e;
  Status s;
  while ((s = source.next(e)).is_ok()) events.push_back(e);
  EXPECT_EQ(s.code(), Status::Code::kEndOfStream) << s.to_string();
  return events;
}

// The events of a run and the source that made them. The source (and so its library) must outlive
// the events: their clouds were allocated by the module's code.
struct SimRun {
  std::shared_ptr<Source> source;
  std::vector<Event> events;
};

// Simulates `text` into `dir` as a dataset; returns the events as the sim source emitted them.
SimRun simulate(const std::string& text, const fs::path& dir, int threads, long long seed = -1) {
  fs::create_directories(dir);
  const fs::path file = dir.parent_path() / (dir.filename().string() + ".yaml");
  std::ofstream(file) << text;
  Config params =
      Config::parse("scenario: '" + file.string() + "'\ncache_dir: '" + dir.string() + "'\nseed: " + std::to_string(seed) + "\n");
  auto source = make_source("sim", params, threads, "");
  EXPECT_TRUE(source.is_ok()) << source.status().to_string();
  if (!source) return {};
  SimRun run;
  run.source = *source;
  const SourceInfo info = run.source->info();
  EXPECT_EQ(info.map_path, (dir / "map.pcd").string());
  DatasetWriter writer;
  DatasetMetadata meta;
  meta.description = info.description;
  meta.T_imu_lidar = info.T_imu_lidar.value_or(Isometry3::Identity());
  EXPECT_TRUE(writer.open(dir.string(), meta).is_ok());
  run.events = drain(*run.source);
  for (const Event& e : run.events) EXPECT_TRUE(writer.write(e).is_ok());
  EXPECT_TRUE(writer.close().is_ok());
  EXPECT_EQ(writer.num_scans(), *info.num_scans);
  return run;
}

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<fs::path> files_under(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out.push_back(fs::relative(e.path(), dir));
  std::sort(out.begin(), out.end());
  return out;
}

template <typename T>
bool bits_equal(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// Bitwise comparison of two events; "" when equal, else what differs.
std::string compare(const Event& a, const Event& b) {
  if (a.index() != b.index()) return "different kinds";
  if (const auto* imu = std::get_if<ImuSample>(&a)) {
    const auto& y = std::get<ImuSample>(b);
    if (std::memcmp(&imu->stamp, &y.stamp, sizeof(double)) != 0) return "imu stamp";
    if (std::memcmp(imu->acc.data(), y.acc.data(), 3 * sizeof(double)) != 0) return "imu acc";
    if (std::memcmp(imu->gyro.data(), y.gyro.data(), 3 * sizeof(double)) != 0) return "imu gyro";
  } else if (const auto* scan = std::get_if<Scan>(&a)) {
    const auto& y = std::get<Scan>(b);
    if (scan->index != y.index) return "scan index";
    const PointCloud &p = *scan->cloud, &q = *y.cloud;
    if (std::memcmp(&p.stamp, &q.stamp, sizeof(double)) != 0) return "scan stamp";
    if (p.size() != q.size()) return "scan size " + std::to_string(p.size()) + " vs " + std::to_string(q.size());
    if (!bits_equal(p.points, q.points)) return "scan points";
    if (!bits_equal(p.times, q.times)) return "scan times";
    if (!bits_equal(p.intensities, q.intensities)) return "scan intensities";
    if (!bits_equal(p.rings, q.rings)) return "scan rings";
  } else if (const auto* pose = std::get_if<ReferencePose>(&a)) {
    const auto& y = std::get<ReferencePose>(b);
    if (std::memcmp(&pose->stamp, &y.stamp, sizeof(double)) != 0) return "pose stamp";
    if (std::memcmp(pose->T_world_imu.matrix().data(), y.T_world_imu.matrix().data(), 16 * sizeof(double)) != 0) {
      std::ostringstream s;
      s << "pose matrix\n" << pose->T_world_imu.matrix() << "\nvs\n" << y.T_world_imu.matrix();
      return s.str();
    }
  }
  return "";
}

TEST(SimDataset, SameSeedSameBytesWhateverTheThreadCount) {
  const fs::path root = testing::fresh_dir("determinism");
  simulate(scenario_text("mid360"), root / "a", 1);
  simulate(scenario_text("mid360"), root / "b", 2);
  const std::vector<fs::path> files = files_under(root / "a");
  ASSERT_EQ(files, files_under(root / "b"));
  ASSERT_GT(files.size(), 20u);
  for (const fs::path& f : files) EXPECT_EQ(file_bytes(root / "a" / f), file_bytes(root / "b" / f)) << f;

  // Another seed: other noise, other bytes.
  simulate(scenario_text("mid360"), root / "c", 2, 22);
  EXPECT_NE(file_bytes(root / "a" / "scans" / "000010.pcd"), file_bytes(root / "c" / "scans" / "000010.pcd"));
  EXPECT_NE(file_bytes(root / "a" / "imu.csv"), file_bytes(root / "c" / "imu.csv"));
  EXPECT_NE(file_bytes(root / "c" / "scenario.yaml").find("seed: 22"), std::string::npos);
}

TEST(SimDataset, ReadingTheDatasetBackGivesTheSameEventsBitForBit) {
  ModuleHost host;
  if (!host.find(ModuleKind::kSource, "dataset")) GTEST_SKIP() << "the source/dataset module is not built";
  for (const std::string sensor : {"mid360", "vlp16", "kinect"}) {
    const fs::path dir = testing::fresh_dir("roundtrip_" + sensor) / "data";
    const SimRun run = simulate(scenario_text(sensor), dir, 2);
    const std::vector<Event>& simulated = run.events;
    ASSERT_GT(simulated.size(), 500u);
    auto dataset = make_source("dataset", Config::parse("path: '" + dir.string() + "'\n"), 1, "");
    ASSERT_TRUE(dataset.is_ok()) << dataset.status().to_string();
    const SimRun reread{*dataset, drain(**dataset)};
    const std::vector<Event>& read = reread.events;
    ASSERT_EQ(read.size(), simulated.size()) << sensor;
    std::size_t empty_scans = 0;
    for (std::size_t i = 0; i < read.size(); ++i) {
      ASSERT_EQ(compare(simulated[i], read[i]), "") << sensor << ": event " << i;
      if (const auto* scan = std::get_if<Scan>(&read[i])) empty_scans += scan->cloud->empty() ? 1 : 0;
    }
    EXPECT_GE(empty_scans, 2u) << sensor;  // the blackout
    const SourceInfo info = (*dataset)->info();
    EXPECT_EQ(info.map_path, (dir / "map.pcd").string());
    ASSERT_TRUE(info.T_imu_lidar.has_value());
    const Eigen::Matrix4d a = info.T_imu_lidar->matrix(), b = run.source->info().T_imu_lidar->matrix();
    EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(a)), 0) << a << "\nvs\n" << b;
  }
}

TEST(SimDataset, CanonicalPosesSurviveTheTumFileBitForBit) {
  const fs::path dir = testing::fresh_dir("tum");
  DatasetWriter writer;
  ASSERT_TRUE(writer.open(dir.string(), {}).is_ok());
  std::vector<ReferencePose> poses;
  Rng rng(3);
  for (int i = 0; i < 20000; ++i) {
    ReferencePose p;
    p.stamp = 1e9 + 0.1 * i;
    Eigen::Quaterniond q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
    if (i % 4 == 1)
      q = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Vector3(rng.normal(), rng.normal(), rng.normal()).normalized()));
    if (i % 4 == 2) q = Eigen::Quaterniond(Eigen::AngleAxisd(1e-9 * rng.normal(), Vector3::UnitZ()));
    p.T_world_imu.linear() = q.normalized().toRotationMatrix();
    p.T_world_imu.translation() = Vector3(rng.normal(), rng.normal(), rng.normal()) * 100.0;
    p.T_world_imu = tum_canonical(p.T_world_imu);
    EXPECT_LT((p.T_world_imu.linear() - q.normalized().toRotationMatrix()).norm(), 1e-12);
    poses.push_back(p);
    ASSERT_TRUE(writer.write(p).is_ok());
  }
  ASSERT_TRUE(writer.close().is_ok());
  auto read = read_tum((dir / "groundtruth.tum").string());
  ASSERT_TRUE(read.is_ok()) << read.status().to_string();
  ASSERT_EQ(read->size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    ASSERT_EQ(compare(poses[i], (*read)[i]), "") << i;
  }
}

TEST(SimDataset, IntervalsFileRoundTrips) {
  const fs::path dir = testing::fresh_dir("intervals");
  const std::vector<DatasetInterval> in = {{1.5, 2.25, "blackout"}, {10.0, 20.125, "C_shaking"}};
  ASSERT_TRUE(write_intervals_csv((dir / "intervals.csv").string(), in).is_ok());
  auto out = read_challenge_intervals((dir / "intervals.csv").string());
  ASSERT_TRUE(out.is_ok()) << out.status().to_string();
  ASSERT_EQ(out->size(), 2u);
  EXPECT_EQ((*out)[1].label, "C_shaking");
  EXPECT_EQ((*out)[1].end_s, 20.125);
  std::ofstream(dir / "bad.csv") << "# start_s,end_s,label\n1,2,ok\n3,x,bad\n";
  auto bad = read_challenge_intervals((dir / "bad.csv").string());
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("bad.csv:3"), std::string::npos) << bad.status().message();
}

TEST(SimDataset, TetherSimWritesADatasetFolder) {
  const fs::path root = testing::fresh_dir("cli");
  std::ofstream(root / "s.yaml") << scenario_text("mid360");
  const std::string cmd = std::string(TETHER_BINARY_DIR) + "/bin/tether sim " + (root / "s.yaml").string() + " --out " +
                          (root / "out").string() + " --seed 5 --set trajectory.speed=0.8 --no-progress > " +
                          (root / "stdout.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << file_bytes(root / "stdout.txt");
  const std::string out = file_bytes(root / "stdout.txt");
  EXPECT_NE(out.find("25 frames"), std::string::npos) << out;
  EXPECT_NE(out.find("x real time"), std::string::npos) << out;
  for (const char* f : {"dataset.yaml", "scans/000000.pcd", "scans/000024.pcd", "scans/stamps.txt", "imu.csv", "groundtruth.tum",
                        "map.pcd", "scenario.yaml", "intervals.csv"}) {
    EXPECT_TRUE(fs::exists(root / "out" / f)) << f;
  }
  const std::string scenario = file_bytes(root / "out" / "scenario.yaml");
  EXPECT_NE(scenario.find("seed: 5"), std::string::npos) << scenario;
  EXPECT_NE(scenario.find("speed: 0.8"), std::string::npos) << scenario;
  EXPECT_NE(file_bytes(root / "out" / "intervals.csv").find("blackout"), std::string::npos);

  // A bad override is an invalid-input exit with the key path.
  const std::string bad = std::string(TETHER_BINARY_DIR) + "/bin/tether sim " + (root / "s.yaml").string() + " --out " +
                          (root / "out2").string() + " --set trajectory.sped=1 --no-progress > " + (root / "bad.txt").string() +
                          " 2>&1";
  const int code = std::system(bad.c_str());
  EXPECT_EQ(WEXITSTATUS(code), 2);
  EXPECT_NE(file_bytes(root / "bad.txt").find("trajectory.sped"), std::string::npos) << file_bytes(root / "bad.txt");
}

}  // namespace
}  // namespace tether::sim
