// Registration benchmark: tether's vgicp and ndt modules against PCL 1.13's
// GeneralizedIterativeClosestPoint and NormalDistributionsTransform on the same downsampled
// inputs (0.25 m voxel grid), at 1 and 2 threads, on the small_gicp pair, KITTI 00 1 -> 0 and 5 -> 0.
// Prints Google Benchmark's lines, then one table: covariance estimation, target build, one
// full alignment from identity, one cost+Hessian evaluation, and the final error.
#include "../../registration/conformance/test_scenes.hpp"

#include <tether/engine/host.hpp>
#include <tether/lie.hpp>
#include <tether/registration.hpp>

#include <benchmark/benchmark.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/ndt.h>

#include <unistd.h>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace {

using tether::Isometry3;
using tether::testing::RegistrationPair;

struct Row {
  std::string data, method;
  int threads = 1;
  std::size_t source_points = 0, target_points = 0;
  double error_mm = -1.0, error_deg = -1.0;
  int iterations = 0;
};

std::map<std::string, double> g_times_ms;  // benchmark name -> wall ms per iteration
std::map<std::string, double> g_cpu_ms;    // benchmark name -> main-thread CPU ms per iteration
std::vector<Row> g_rows;
std::map<std::string, Isometry3> g_initial_guess;  // pair name -> where every method starts (default identity)

Isometry3 initial_guess(const RegistrationPair& pair) {
  const auto it = g_initial_guess.find(pair.name);
  return it == g_initial_guess.end() ? Isometry3::Identity() : it->second;
}

class TableReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      if (run.run_type != Run::RT_Iteration) continue;
      g_times_ms[run.benchmark_name()] = run.GetAdjustedRealTime();  // unit set to ms below
      g_cpu_ms[run.benchmark_name()] = run.GetAdjustedCPUTime();
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

std::shared_ptr<tether::RegistrationBackend> make_backend(const std::string& module, const std::string& yaml, int threads) {
  static tether::ModuleHost host;
  auto info = host.find(tether::ModuleKind::kRegistration, module);
  auto created = host.create<tether::RegistrationBackend>(module);
  if (!info || !created) {
    std::fprintf(stderr, "cannot load module %s\n", module.c_str());
    std::exit(1);
  }
  tether::ModuleContext context;
  context.num_threads = threads;
  const tether::Status status = (*created)->configure(tether::with_defaults(tether::Config::parse(yaml), info->params), context);
  if (!status) {
    std::fprintf(stderr, "%s\n", status.to_string().c_str());
    std::exit(1);
  }
  return *created;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const tether::PointCloud& cloud) {
  auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  out->reserve(cloud.size());
  for (const auto& p : cloud.points) out->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return out;
}

void record_error(Row& row, const RegistrationPair& pair, const Isometry3& T) {
  row.error_mm = tether::testing::translation_error(pair.T_target_source, T) * 1e3;
  row.error_deg = tether::testing::rotation_error(pair.T_target_source, T) * 180.0 / M_PI;
}

void register_tether(const std::shared_ptr<RegistrationPair>& pair, const std::string& module, const std::string& yaml,
                     int threads) {
  auto backend = make_backend(module, yaml, threads);
  const std::string prefix = pair->name + "/" + module + "/t" + std::to_string(threads);
  // Models built once for the align and evaluate benchmarks and for the error.
  auto source = backend->build_source(pair->source);
  auto target = backend->build_target(pair->target);
  if (!source || !target) {
    std::fprintf(stderr, "%s: build failed\n", prefix.c_str());
    std::exit(1);
  }
  Row row{pair->name, module, threads, pair->source.size(), pair->target.size()};
  const Isometry3 guess = initial_guess(*pair);
  auto aligned = backend->align(**target, **source, guess, tether::AlignSettings{});
  if (aligned) {
    record_error(row, *pair, aligned->T_target_source);
    row.iterations = aligned->iterations;
  }
  g_rows.push_back(row);
  const auto s = *source;
  const auto t = *target;
  benchmark::RegisterBenchmark((prefix + "/covariances").c_str(), [=](benchmark::State& state) {
    for (auto _ : state) benchmark::DoNotOptimize(backend->build_source(pair->source));
  })->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark((prefix + "/target").c_str(), [=](benchmark::State& state) {
    for (auto _ : state) benchmark::DoNotOptimize(backend->build_target(pair->target));
  })->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark((prefix + "/align").c_str(), [=](benchmark::State& state) {
    for (auto _ : state) benchmark::DoNotOptimize(backend->align(*t, *s, guess, tether::AlignSettings{}));
  })->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark((prefix + "/evaluate").c_str(), [=](benchmark::State& state) {
    tether::RegistrationTerms terms;
    for (auto _ : state) benchmark::DoNotOptimize(backend->evaluate(*t, *s, pair->T_target_source, terms));
  })->Unit(benchmark::kMillisecond);
}

void register_pcl(const std::shared_ptr<RegistrationPair>& pair) {
  const auto source = to_pcl(pair->source);
  const auto target = to_pcl(pair->target);
  const Eigen::Matrix4f guess = initial_guess(*pair).matrix().cast<float>();
  const auto gicp_align = [=](Isometry3* result) {
    pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
    gicp.setMaxCorrespondenceDistance(1.0);
    gicp.setInputSource(source);
    gicp.setInputTarget(target);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    gicp.align(aligned, guess);
    if (result) result->matrix() = gicp.getFinalTransformation().cast<double>();
  };
  const auto ndt_align = [=](bool build_only, Isometry3* result) {
    pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
    ndt.setResolution(1.0);
    ndt.setStepSize(0.1);
    ndt.setTransformationEpsilon(1e-4);  // compared with the squared step in PCL 1.13
    ndt.setMaximumIterations(35);
    ndt.setInputTarget(target);
    if (build_only) return;
    ndt.setInputSource(source);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    ndt.align(aligned, guess);
    if (result) result->matrix() = ndt.getFinalTransformation().cast<double>();
  };
  Row gicp_row{pair->name, "pcl_gicp", 1, pair->source.size(), pair->target.size()};
  Isometry3 T = Isometry3::Identity();
  gicp_align(&T);
  record_error(gicp_row, *pair, T);
  g_rows.push_back(gicp_row);
  Row ndt_row{pair->name, "pcl_ndt", 1, pair->source.size(), pair->target.size()};
  ndt_align(false, &T);
  record_error(ndt_row, *pair, T);
  g_rows.push_back(ndt_row);
  // GICP estimates both clouds' covariances and builds its kd-trees inside align().
  benchmark::RegisterBenchmark((pair->name + "/pcl_gicp/t1/align").c_str(), [=](benchmark::State& state) {
    for (auto _ : state) gicp_align(nullptr);
  })->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark((pair->name + "/pcl_ndt/t1/target").c_str(), [=](benchmark::State& state) {
    for (auto _ : state) ndt_align(true, nullptr);
  })->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark((pair->name + "/pcl_ndt/t1/align").c_str(), [=](benchmark::State& state) {
    for (auto _ : state) ndt_align(false, nullptr);
  })->Unit(benchmark::kMillisecond);
}

double time_of(const std::string& name, bool cpu = false) {
  const auto& times = cpu ? g_cpu_ms : g_times_ms;
  auto it = times.find(name);
  return it == times.end() ? -1.0 : it->second;
}

void print_table() {
  double load[3] = {0, 0, 0};
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = -1;
    std::fclose(f);
  }
  std::printf(
      "\nRegistration benchmark (wall ms per call; align from identity, KITTI 5 -> 0 from the constant-velocity\n"
      "guess; 0.25 m voxel-grid inputs; vgicp coarse-to-fine 1.0 then 0.25 m, set VGICP_YAML to change it;\n"
      "load average %.1f on %ld cores while it ran; 'cpu' = CPU ms of the calling thread)\n",
      load[0], sysconf(_SC_NPROCESSORS_ONLN));
  std::printf("%-16s %-9s %3s %7s %7s %9s %9s %9s %9s %9s %12s %10s %10s %5s\n", "data", "method", "thr", "source", "target",
              "cov", "target", "align", "align cpu", "total", "eval/10k/thr", "err [mm]", "err [deg]", "iter");
  for (const Row& row : g_rows) {
    const std::string prefix = row.data + "/" + row.method + "/t" + std::to_string(row.threads);
    const double cov = time_of(prefix + "/covariances");
    const double target = time_of(prefix + "/target");
    const double align = time_of(prefix + "/align");
    const double align_cpu = time_of(prefix + "/align", true);
    const double eval = time_of(prefix + "/evaluate");
    double total = align;
    // tether: cov = source covariances, target = target covariances + voxel map, align alone.
    // PCL GICP: everything inside align; PCL NDT: target = grid build, align includes it.
    if (row.method == "vgicp" || row.method == "ndt") total = cov + target + align;
    const auto cell = [](double v) {
      static char buffers[10][16];
      static int next = 0;
      char* b = buffers[next++ % 10];
      if (v < 0)
        std::snprintf(b, 16, "%s", "-");
      else
        std::snprintf(b, 16, "%.2f", v);
      return b;
    };
    const double eval_norm = eval < 0 ? -1.0 : eval * row.threads * 1e4 / static_cast<double>(row.source_points);
    std::printf("%-16s %-9s %3d %7zu %7zu %9s %9s %9s %9s %9s %12s %10.1f %10.3f %5s\n", row.data.c_str(), row.method.c_str(),
                row.threads, row.source_points, row.target_points, cell(cov), cell(target), cell(align), cell(align_cpu),
                cell(total), cell(eval_norm), row.error_mm, row.error_deg,
                row.iterations > 0 ? std::to_string(row.iterations).c_str() : "-");
  }
  std::printf(
      "\nPCL GICP: covariances and kd-trees are built inside align (total = align). PCL NDT: align\n"
      "includes the grid build (target column alone). PCL 1.13 GICP and NDT are single-threaded.\n"
      "KITTI errors are against reference rows that do not describe these scans (~0.17 m a frame; see\n"
      "load_kitti_pair in tests/registration/conformance/test_scenes.cpp).\n");
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  auto small = tether::testing::load_small_gicp_pair(0.25);
  auto kitti = tether::testing::load_kitti_pair(1, 0, 0.25);
  // 0.5 s apart, 3.6 m of travel: the harder pair. Its reference rows do not describe these
  // scans (0.72-0.76 m off for every method, PCL's included; see load_kitti_pair).
  auto kitti5 = tether::testing::load_kitti_pair(5, 0, 0.25);
  auto T_0_1 = tether::testing::kitti_T_velo0_velo(1);
  if (!small || !kitti || !kitti5 || !T_0_1) {
    std::fprintf(stderr, "cannot load data from %s\n", tether::testing::shared_data_dir().c_str());
    return 1;
  }
  // Frame 5 is 4.3 m ahead: every method starts from frame 1's motion extrapolated (what odometry
  // would predict), as the conformance suite does.
  g_initial_guess[kitti5->name] = tether::se3_exp(5.0 * tether::se3_log(*T_0_1));
  for (auto pair : {std::make_shared<RegistrationPair>(std::move(*small)), std::make_shared<RegistrationPair>(std::move(*kitti)),
                    std::make_shared<RegistrationPair>(std::move(*kitti5))}) {
    for (int threads : {1, 2}) {
      // The finest level at the inputs' leaf: 6.8 mm / 0.29 deg on the small pair (11.2 mm /
      // 0.34 deg stopping at 0.5 m), the same on KITTI. 1.0 m first keeps KITTI 1 -> 0's basin
      // (0.5 then 0.25 m lands 0.7 m off from identity); a 0.5 m middle level adds nothing but
      // target build time.
      register_tether(pair, "vgicp",
                      std::getenv("VGICP_YAML") ? std::getenv("VGICP_YAML")
                                                : "{resolution: 0.25, k_neighbors: 10, coarse_levels: 1, coarse_factor: 4.0}",
                      threads);
      register_tether(pair, "ndt", "{resolution: 1.0}", threads);
    }
    register_pcl(pair);
  }
  TableReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  print_table();
  benchmark::Shutdown();
  return 0;
}
