#include <tether/estimator/estimator.hpp>
#include <tether/estimator/global_init.hpp>
#include <tether/global_localizer.hpp>
#include <tether/eval.hpp>
#include <tether/io.hpp>
#include <tether/map_cache.hpp>
#include <tether/lie.hpp>
#include <tether/log.hpp>
#include <tether/pipeline.hpp>
#include <tether/preprocessor.hpp>
#include <tether/registration.hpp>
#include <tether/sink.hpp>
#include <tether/source.hpp>

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>

namespace tether {

namespace {

PipelineSection module_section(const std::string& key, PipelineSection::Shape shape, ModuleKind kind, const std::string& doc) {
  PipelineSection s;
  s.key = key;
  s.shape = shape;
  s.kind = kind;
  s.doc = doc;
  return s;
}

std::vector<PipelineSection> make_sections() {
  using Shape = PipelineSection::Shape;
  std::vector<PipelineSection> sections;
  sections.push_back(module_section("source", Shape::kModule, ModuleKind::kSource, "where scans and IMU samples come from"));
  sections.back().required = true;
  {
    PipelineSection s;
    s.key = "extrinsics";
    s.doc = "sensor extrinsics";
    s.params.add_double_list("T_imu_lidar", {}, "m, rad",
                             "lidar pose in the IMU frame: [x, y, z, roll, pitch, yaw] or [x, y, z, qx, qy, qz, qw]; "
                             "default: what the source says, else identity");
    sections.push_back(s);
  }
  sections.push_back(module_section("preprocess", Shape::kModuleList, ModuleKind::kPreprocess,
                                    "the chain every scan goes through, in order (points in the IMU frame)"));
  {
    PipelineSection s;
    s.key = "map";
    s.doc = "the prior map";
    s.params.add_input_path("path", "", "prior map (PCD or PLY, world frame, z up); default: the source's map");
    s.params.add_bool("cache", true, "keep the registration model of the map in a cache file next to it");
    sections.push_back(s);
  }
  sections.push_back(module_section("registration", Shape::kModule, ModuleKind::kRegistration,
                                    "the registration backend of every registration factor"));
  {
    PipelineSection s;
    s.key = "estimator";
    s.doc = "the sliding-window estimator";
    const EstimatorSettings d;
    ParamTable& t = s.params;
    t.add_enum("mode", d.mode, {"tight", "odometry", "decoupled"},
               "tight: the paper; odometry: no map factors; decoupled: scan-to-map + IMU prediction only");
    t.add_double("window", d.window, "s", "frames older than this are marginalized").range(0.0, 60.0);
    t.add_int("scan_to_scan", d.scan_to_scan, "", "N_pre: scan-to-scan factors from the newest frame to its predecessors").range(0, 20);
    t.add_double("imu.acc_noise", d.imu.acc_noise, "m/s^2/sqrt(Hz)", "accelerometer white noise density").range(1e-6, 10.0);
    t.add_double("imu.gyro_noise", d.imu.gyro_noise, "rad/s/sqrt(Hz)", "gyro white noise density").range(1e-7, 1.0);
    t.add_double("imu.acc_bias_random_walk", d.imu.acc_bias_random_walk, "m/s^3/sqrt(Hz)", "accelerometer bias random walk").range(1e-8, 1.0);
    t.add_double("imu.gyro_bias_random_walk", d.imu.gyro_bias_random_walk, "rad/s^2/sqrt(Hz)", "gyro bias random walk").range(1e-9, 1.0);
    t.add_double("gravity", d.gravity, "m/s^2", "gravity magnitude (along -z of the map)").range(9.0, 10.5);
    t.add_double("registration.weight", d.registration.weight, "", "scales every registration factor against the IMU").range(1e-6, 1e6);
    t.add_double("registration.relinearize_rotation", d.registration.relinearize_rotation, "rad",
                 "re-evaluate a registration factor when its relative pose rotated more than this").range(0.0, 1.0);
    t.add_double("registration.relinearize_translation", d.registration.relinearize_translation, "m",
                 "... or moved more than this").range(0.0, 10.0);
    t.add_double("registration.eigen_floor", d.registration.eigen_floor, "",
                 "Hessian directions with eigenvalue below this times the largest are left to the IMU").range(0.0, 1.0);
    t.add_int("max_iterations", d.max_iterations, "", "Levenberg-Marquardt iterations per frame").range(1, 100);
    t.add_int("solve_rounds", d.solve_rounds, "", "solves per frame, registration factors relinearized before each").range(1, 20);
    t.add_bool("relinearize_in_solver", d.relinearize_in_solver,
               "re-evaluate registration factors inside the solver whenever they move (more backend calls)");
    t.add_bool("prealign", d.prealign, "register the newest frame alone (to the map, else the previous frame) before the window solve");
    t.add_int("prealign_iterations", d.prealign_iterations, "", "iterations of that alignment").range(1, 100);
    t.add_double("prealign_max_rotation", d.prealign_max_rotation, "rad", "a larger correction of the IMU prediction is not trusted").range(0.0, 3.2);
    t.add_double("prealign_max_translation", d.prealign_max_translation, "m", "... nor a larger shift").range(0.0, 100.0);
    t.add_double("max_solver_time", d.max_solver_time, "s", "solver time budget per frame").range(1e-3, 10.0);
    t.add_int("min_points", d.min_points, "", "fewer points after preprocessing: no registration factors").range(0, 1000000);
    t.add_double("off_map_inlier_fraction", d.off_map_inlier_fraction, "", "map inliers / points below this: tracking off map").range(0.0, 1.0);
    t.add_double("lost_after", d.lost_after, "s",
                 "off the map this long where the map has been mapped (its footprint): lost (0: never)")
        .range(0.0, 3600.0);
    t.add_double("footprint_cell", 1.0, "m", "cells of the map's footprint (seen from above) for `lost`").range(0.1, 100.0);
    t.add_double("on_map_sigma", d.on_map_sigma, "m",
                 "integrity: a larger standard deviation of the position (the window's marginal covariance) is not "
                 "tracking_on_map but degraded")
        .range(0.0, 100.0);
    t.add_double("lost_sigma", d.lost_sigma, "m", "integrity: a larger one is lost until re-localized (0: never)").range(0.0, 1000.0);
    t.add_double("integrity_acceleration", d.integrity_acceleration, "m/s^2",
                 "integrity: unmodelled acceleration error while no registration constrains a horizontal direction "
                 "(adds 0.5 a t^2 to the position's uncertainty)")
        .range(0.0, 10.0);
    t.add_double("integrity_drift", d.integrity_drift, "", "integrity: odometry drift per distance travelled off the map").range(0.0, 1.0);
    t.add_double("integrity_speed", d.integrity_speed, "m/s", "integrity: how fast the sensor may have moved during an IMU gap")
        .range(0.0, 100.0);
    t.add_double("integrity_ratio", d.integrity_ratio, "",
                 "integrity: weakest / strongest horizontal registration information below this leaves a direction unconstrained")
        .range(0.0, 1.0);
    t.add_double("degenerate_ratio", d.degenerate_ratio, "", "smallest / largest registration Hessian eigenvalue below this: degraded").range(0.0, 1.0);
    t.add_double("max_imu_gap", d.max_imu_gap, "s", "longer IMU gaps get no IMU factor: the pose is held loosely (and lost: integrity_speed)").range(0.0, 100.0);
    sections.push_back(s);
  }
  {
    PipelineSection s;
    s.key = "init";
    s.doc = "how the estimator starts";
    const EstimatorSettings d;
    ParamTable& t = s.params;
    t.add_double_list("pose", {}, "m", "initial T_world_imu: [x, y, z, qx, qy, qz, qw] or [x, y, z, roll, pitch, yaw] (rad)");
    t.add_bool("from_reference", false, "start from the source's first reference pose (simulation, evaluation)");
    t.add_double_list("velocity", {0.0, 0.0, 0.0}, "m/s", "initial velocity in the world").size(3);
    t.add_double("rotation_sigma", d.init_rotation_sigma, "rad", "prior on the initial rotation").range(1e-6, 10.0);
    t.add_double("position_sigma", d.init_position_sigma, "m", "prior on the initial position").range(1e-6, 1000.0);
    t.add_double("velocity_sigma", d.init_velocity_sigma, "m/s", "prior on the initial velocity").range(1e-6, 100.0);
    t.add_double("acc_bias_sigma", d.init_acc_bias_sigma, "m/s^2", "prior on the initial accelerometer bias").range(1e-6, 10.0);
    t.add_double("gyro_bias_sigma", d.init_gyro_bias_sigma, "rad/s", "prior on the initial gyro bias").range(1e-7, 1.0);
    const GlobalInitSettings g;
    t.add_double("gravity_window", g.gravity.window, "s", "global start: frames of LiDAR odometry + IMU for gravity and IMU state").range(0.3, 30.0);
    t.add_double("scan_span", g.scan_span, "s", "global start: the window's last frames merged into the scan that is searched").range(0.0, 30.0);
    t.add_int("max_scan_points", static_cast<int>(g.max_scan_points), "",
              "global start: that scan is thinned to at most this many points (regular stride) for search and refinement")
        .range(1000, 10000000);
    t.add_int("max_hypotheses", static_cast<int>(g.max_hypotheses), "", "global start: hypotheses refined and verified").range(1, 100);
    t.add_double("min_inlier_fraction", g.min_inlier_fraction, "", "global start: a refined hypothesis keeps this share of the scan on the map").range(0.0, 1.0);
    t.add_double("min_margin", g.min_margin, "", "global start: ... and this much more of it on the map's surface than the best distinct place").range(0.0, 1.0);
    t.add_double("surface_distance", g.surface_distance, "m",
                 "global start: a point is on the map's surface when a map point shares its voxel of this edge, or a "
                 "neighbouring one; the margin is then taken on that share (0: on the inlier fraction)")
        .range(0.0, 2.0);
    t.add_double("retry_interval", g.retry_interval, "s", "global start: time between attempts while nothing verifies").range(0.0, 60.0);
    t.add_double("map_gravity_sigma", g.map_gravity_sigma, "rad",
                 "global start: velocity and biases are estimated again with the verified pose's gravity direction held "
                 "this tightly (0: the window's own)")
        .range(0.0, 1.0);
    t.add_double_list("hint", {}, "m", "global start: [x, y, radius]: search only there");
    t.add_bool("relocalize", true,
               "when tracking is `lost`, search with the `global:` localizer near the estimate and restart there "
               "(applies with a map and a `global:` localizer; off in odometry mode)");
    t.add_double("relocalize_span", 0.0, "s",
                 "re-localization: the last frames (since the last gap in the data) merged into the scan searched "
                 "(0: init.scan_span)")
        .range(0.0, 120.0);
    t.add_double("relocalize_radius", 20.0, "m", "re-localization: search this far around the lost estimate (0: the whole map)")
        .range(0.0, 1e6);
    sections.push_back(s);
  }
  sections.push_back(module_section("global", Shape::kModule, ModuleKind::kGlobal,
                                    "global localizer for a start without init.pose (bbs2d, bbs4d, ...)"));
  sections.push_back(module_section("factors", Shape::kModuleList, ModuleKind::kFactor,
                                    "factor plugins: extra constraints in the sliding window"));
  sections.back().module_key = "plugin";
  sections.push_back(module_section("sinks", Shape::kModuleList, ModuleKind::kSink, "where the output frames go"));
  {
    PipelineSection s;
    s.key = "run";
    s.doc = "how the run is executed";
    s.params.add_int("threads", 2, "", "threads modules may use for their parallel work").range(1, 256);
    s.params.add_int("max_frames", -1, "", "stop after this many scans; -1 for all").at_least(-1);
    sections.push_back(s);
  }
  return sections;
}

const PipelineSection* find_section(const std::string& key) {
  for (const PipelineSection& s : pipeline_sections()) {
    if (s.key == key) return &s;
  }
  return nullptr;
}

// Validates one module instance (a map with a `module:` key) and its parameters.
void check_module_instance(const Config& node, const PipelineSection& section, const ModuleHost& host,
                           std::map<std::string, Result<ModuleInfo>>& cache, std::vector<Diagnostic>& out) {
  if (!node.is_map()) {
    out.push_back({node.location(), "expected a map with a '" + section.module_key + ":' key"});
    return;
  }
  if (!node.has(section.module_key)) {
    SourceLocation where = node.location();
    where.path += "." + section.module_key;
    out.push_back({where, std::string("missing required key: the ") + to_string(section.kind) + " module to use"});
    return;
  }
  const Config name_node = node[section.module_key];
  if (!name_node.is_scalar()) {
    out.push_back({name_node.location(), "expected a module name"});
    return;
  }
  const std::string name = name_node.scalar();
  const std::string cache_key = std::string(to_string(section.kind)) + "/" + name;
  auto it = cache.find(cache_key);
  if (it == cache.end()) it = cache.emplace(cache_key, host.find(section.kind, name)).first;
  if (!it->second) {
    out.push_back({name_node.location(), it->second.status().message()});
    return;
  }
  ValidationOptions options;
  options.reserved_keys = {section.module_key, "name"};
  validate(node, it->second->params, options, out);
  if (node.has("name") && !node["name"].is_scalar()) out.push_back({node["name"].location(), "expected an instance name"});
}

std::string instance_name(const Config& node, const std::string& module_key) {
  if (node.has("name") && node["name"].is_scalar()) return node["name"].scalar();
  return node[module_key].scalar();
}

std::atomic<bool> g_stop_requested{false};

extern "C" void handle_stop_signal(int) { g_stop_requested.store(true); }

// Restores the previous handlers when the run ends.
class StopSignalScope {
 public:
  StopSignalScope() {
    g_stop_requested.store(false);
    previous_int_ = std::signal(SIGINT, handle_stop_signal);
    previous_term_ = std::signal(SIGTERM, handle_stop_signal);
  }
  ~StopSignalScope() {
    std::signal(SIGINT, previous_int_);
    std::signal(SIGTERM, previous_term_);
  }
  StopSignalScope(const StopSignalScope&) = delete;
  StopSignalScope& operator=(const StopSignalScope&) = delete;

 private:
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

class ProgressBar {
 public:
  ProgressBar(bool enabled, std::optional<std::size_t> total_frames, std::optional<double> duration)
      : enabled_(enabled && isatty(STDERR_FILENO)), total_(total_frames), duration_(duration) {}

  void update(std::size_t frames, double elapsed_data) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    double fraction = -1.0;
    if (total_ && *total_ > 0) fraction = static_cast<double>(frames) / static_cast<double>(*total_);
    else if (duration_ && *duration_ > 0) fraction = elapsed_data / *duration_;
    if (fraction >= 0.0) {
      fraction = std::clamp(fraction, 0.0, 1.0);
      const int width = 30, filled = static_cast<int>(fraction * width);
      std::fprintf(stderr, "\r[%s%s] %3d%%  %zu frames  %.1f s", std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(), static_cast<int>(fraction * 100.0), frames, elapsed_data);
    } else {
      std::fprintf(stderr, "\r%zu frames  %.1f s", frames, elapsed_data);
    }
    std::fflush(stderr);
    drawn_ = true;
  }

  void finish() {
    if (enabled_ && drawn_) std::fprintf(stderr, "\n");
  }

 private:
  bool enabled_;
  bool drawn_ = false;
  std::optional<std::size_t> total_;
  std::optional<double> duration_;
  std::chrono::steady_clock::time_point last_{};
};

Result<Isometry3> parse_extrinsic(const Config& node) {
  const std::vector<double> v = node.as<std::vector<double>>();
  Isometry3 T = Isometry3::Identity();
  if (v.size() == 6) {
    T.linear() = (Eigen::AngleAxisd(v[5], Vector3::UnitZ()) * Eigen::AngleAxisd(v[4], Vector3::UnitY()) *
                  Eigen::AngleAxisd(v[3], Vector3::UnitX()))
                     .toRotationMatrix();
  } else if (v.size() == 7) {
    const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      return Status::error(Status::Code::kInvalidArgument, node.location().to_string() + ": the quaternion is not unit length");
    }
    T.linear() = q.normalized().toRotationMatrix();
  } else {
    return Status::error(Status::Code::kInvalidArgument,
                         node.location().to_string() + ": expected 6 ([x y z roll pitch yaw]) or 7 ([x y z qx qy qz qw]) numbers");
  }
  T.translation() = Vector3(v[0], v[1], v[2]);
  return T;
}

template <typename Interface>
Result<std::shared_ptr<Interface>> make_module(const ModuleHost& host, const Config& node, ModuleKind kind,
                                               const std::string& module_key, const ModuleContext& base_context) {
  const std::string name = node[module_key].scalar();
  auto info = host.find(kind, name);
  if (!info) return info.status();
  auto object = host.create_from_file<Interface>(info->path);
  if (!object) return object.status();
  ModuleContext context = base_context;
  context.instance_name = instance_name(node, module_key);
  Status status;
  try {
    status = (*object)->configure(with_defaults(node, info->params), context);
  } catch (const std::exception& e) {
    status = Status::error(Status::Code::kInvalidArgument, e.what());
  }
  if (!status) {
    return Status::error(status.code(), std::string(to_string(kind)) + " '" + context.instance_name + "': " + status.message());
  }
  return object;
}

}  // namespace

const std::vector<PipelineSection>& pipeline_sections() {
  static const std::vector<PipelineSection> sections = make_sections();
  return sections;
}

Result<Config> load_pipeline(const std::string& path, const std::vector<std::string>& overrides, std::vector<Diagnostic>& problems) {
  Config config;
  try {
    config = Config::load_file(path);
  } catch (const ConfigError& e) {
    problems.push_back({e.where(), e.reason()});
    return Status::error(Status::Code::kParseError, e.what());
  }
  if (!config.is_map()) {
    problems.push_back({config.location(), "a pipeline file is a map of sections (source, preprocess, ...)"});
    return Status::error(Status::Code::kParseError, path + ": not a map");
  }
  bool ok = true;
  for (const std::string& assignment : overrides) {
    const std::size_t eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0) {
      problems.push_back({SourceLocation{"<command line>", 0, 0, assignment}, "expected --set key.path=value"});
      ok = false;
      continue;
    }
    try {
      config.set(assignment.substr(0, eq), assignment.substr(eq + 1));
    } catch (const ConfigError& e) {
      problems.push_back({e.where(), e.reason()});
      ok = false;
    }
  }
  if (!ok) return Status::error(Status::Code::kInvalidArgument, "invalid --set");
  return config;
}

std::vector<Diagnostic> check_pipeline(const Config& pipeline, const ModuleHost& host) {
  std::vector<Diagnostic> out;
  std::vector<std::string> known;
  for (const PipelineSection& s : pipeline_sections()) known.push_back(s.key);
  std::map<std::string, Result<ModuleInfo>> cache;

  for (const std::string& key : pipeline.keys()) {
    const PipelineSection* section = find_section(key);
    const Config node = pipeline[key];
    if (!section) {
      std::string message = "unknown section '" + key + "'";
      if (auto hint = did_you_mean(key, known)) message += " (did you mean '" + *hint + "'?)";
      out.push_back({node.location(), message});
      continue;
    }
    switch (section->shape) {
      case PipelineSection::Shape::kCoreParams:
        validate(node, section->params, ValidationOptions{}, out);
        break;
      case PipelineSection::Shape::kModule:
        check_module_instance(node, *section, host, cache, out);
        break;
      case PipelineSection::Shape::kModuleList: {
        if (node.kind() == Config::Kind::kNull) break;
        if (!node.is_sequence()) {
          out.push_back({node.location(), "expected a list of " + std::string(to_string(section->kind)) + " modules"});
          break;
        }
        std::set<std::string> names;
        for (std::size_t i = 0; i < node.size(); ++i) {
          const Config element = node[i];
          check_module_instance(element, *section, host, cache, out);
          if (element.is_map() && element.has(section->module_key) && element[section->module_key].is_scalar()) {
            const std::string name = instance_name(element, section->module_key);
            if (!names.insert(name).second) {
              out.push_back({element.location(), "two instances named '" + name + "'; give one a different 'name:'"});
            }
          }
        }
        break;
      }
    }
  }
  for (const PipelineSection& s : pipeline_sections()) {
    if (s.required && !pipeline.has(s.key)) {
      out.push_back({SourceLocation{pipeline.location().file, 0, 0, s.key}, "missing required section (" + s.doc + ")"});
    }
  }
  if (pipeline.has("extrinsics") && pipeline["extrinsics"].has("T_imu_lidar")) {
    const Config node = pipeline["extrinsics"]["T_imu_lidar"];
    if (node.is_sequence() && node.size() != 6 && node.size() != 7) {
      out.push_back({node.location(), "expected 6 ([x y z roll pitch yaw]) or 7 ([x y z qx qy qz qw]) numbers, got " +
                                          std::to_string(node.size())});
    }
  }
  return out;
}

TimingStats TimingStats::of(std::vector<double> samples) {
  TimingStats stats;
  if (samples.empty()) return stats;
  std::sort(samples.begin(), samples.end());
  const auto quantile = [&](double q) {
    const double position = q * static_cast<double>(samples.size() - 1);
    const std::size_t lo = static_cast<std::size_t>(position);
    const std::size_t hi = std::min(lo + 1, samples.size() - 1);
    return samples[lo] + (position - static_cast<double>(lo)) * (samples[hi] - samples[lo]);
  };
  stats.median = quantile(0.5);
  stats.p95 = quantile(0.95);
  stats.p99 = quantile(0.99);
  stats.max = samples.back();
  double sum = 0.0;
  for (double s : samples) sum += s;
  stats.mean = sum / static_cast<double>(samples.size());
  return stats;
}

namespace {

// First and last point time of a sweep [s, absolute]; the stamp for a cloud without times.
std::pair<double, double> sweep_span(const PointCloud& cloud) {
  if (!cloud.has_times()) return {cloud.stamp, cloud.stamp};
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (float t : cloud.times) {
    if (!std::isfinite(t)) continue;
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  if (lo > hi) return {cloud.stamp, cloud.stamp};
  return {cloud.stamp + static_cast<double>(lo), cloud.stamp + static_cast<double>(hi)};
}

nlohmann::json timing_json(const TimingStats& t) {
  return {{"median", t.median}, {"p95", t.p95}, {"p99", t.p99}, {"mean", t.mean}, {"max", t.max}};
}

}  // namespace

std::string RunSummary::to_json() const {
  nlohmann::json j;
  j["frames"] = frames;
  j["dropped_frames"] = dropped_frames;
  j["imu_samples"] = imu_samples;
  j["reference_poses"] = reference_poses;
  j["aux_measurements"] = aux_measurements;
  j["points_in"] = points_in;
  j["points_out"] = points_out;
  j["data_duration_s"] = data_duration;
  j["wall_time_s"] = wall_time;
  j["real_time_factor"] = real_time_factor;
  j["estimator"] = estimator;
  j["timings_ms"] = {{"preprocess", timing_json(preprocess_ms)}, {"optimize", timing_json(optimize_ms)}, {"total", timing_json(total_ms)}};
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& [name, stats] : stage_ms) stages[name] = timing_json(stats);
  j["timings_ms"]["stages"] = stages;
  j["output_dir"] = output_dir;
  j["status_counts"] = status_counts;
  if (evaluated) {
    j["evaluation"] = {{"poses", evaluated_poses},       {"ate_rmse_m", ate_rmse},  {"ate_mean_m", ate_mean},
                       {"ate_std_m", ate_std},           {"ate_median_m", ate_median}, {"ate_max_m", ate_max},
                       {"rotation_rmse_deg", rotation_rmse_deg}, {"corruptions", corruptions},
                       {"time_corrupted_s", time_corrupted}};
  }
  j["estimator_stats"] = {{"backend_evaluations", backend_evaluations}, {"marginalized_frames", marginalized_frames}};
  if (init_attempts > 0) {
    j["global_initialization"] = {{"attempts", init_attempts},        {"verified", init_verified},
                                  {"stamp", init_stamp},              {"compute_ms", init_compute_ms},
                                  {"gravity_ms", init_gravity_ms},    {"search_ms", init_search_ms},
                                  {"refine_ms", init_refine_ms}};
  }
  if (relocalization_attempts > 0) {
    j["relocalization"] = {{"attempts", relocalization_attempts}, {"verified", relocalizations}, {"wrong", wrong_relocalizations}};
    nlohmann::json events = nlohmann::json::array();
    for (const Relocalization& r : relocalization_events) {
      const Vector3 p = r.T_world_imu.translation();
      events.push_back({{"stamp", r.stamp}, {"position", {p.x(), p.y(), p.z()}},
                        {"error_m", std::isfinite(r.error_m) ? nlohmann::json(r.error_m) : nlohmann::json(nullptr)}});
    }
    j["relocalization"]["events"] = events;
  }
  if (integrity_evaluated) j["integrity"] = nlohmann::json::parse(format_integrity_json(integrity));
  return j.dump(2);
}

namespace {

EstimatorSettings estimator_settings(const Config& est, const Config& init, int threads) {
  EstimatorSettings s;
  s.mode = est.get<std::string>("mode");
  s.window = est.get<double>("window");
  s.scan_to_scan = est.get<int>("scan_to_scan");
  s.imu.acc_noise = est["imu"].get<double>("acc_noise");
  s.imu.gyro_noise = est["imu"].get<double>("gyro_noise");
  s.imu.acc_bias_random_walk = est["imu"].get<double>("acc_bias_random_walk");
  s.imu.gyro_bias_random_walk = est["imu"].get<double>("gyro_bias_random_walk");
  s.gravity = est.get<double>("gravity");
  s.registration.weight = est["registration"].get<double>("weight");
  s.registration.relinearize_rotation = est["registration"].get<double>("relinearize_rotation");
  s.registration.relinearize_translation = est["registration"].get<double>("relinearize_translation");
  s.registration.eigen_floor = est["registration"].get<double>("eigen_floor");
  s.max_iterations = est.get<int>("max_iterations");
  s.solve_rounds = est.get<int>("solve_rounds");
  s.relinearize_in_solver = est.get<bool>("relinearize_in_solver");
  s.prealign = est.get<bool>("prealign");
  s.prealign_iterations = est.get<int>("prealign_iterations");
  s.prealign_max_rotation = est.get<double>("prealign_max_rotation");
  s.prealign_max_translation = est.get<double>("prealign_max_translation");
  s.max_solver_time = est.get<double>("max_solver_time");
  s.min_points = est.get<int>("min_points");
  s.off_map_inlier_fraction = est.get<double>("off_map_inlier_fraction");
  s.lost_after = est.get<double>("lost_after");
  s.on_map_sigma = est.get<double>("on_map_sigma");
  s.lost_sigma = est.get<double>("lost_sigma");
  s.integrity_acceleration = est.get<double>("integrity_acceleration");
  s.integrity_drift = est.get<double>("integrity_drift");
  s.integrity_speed = est.get<double>("integrity_speed");
  s.integrity_ratio = est.get<double>("integrity_ratio");
  s.degenerate_ratio = est.get<double>("degenerate_ratio");
  s.max_imu_gap = est.get<double>("max_imu_gap");
  s.init_rotation_sigma = init.get<double>("rotation_sigma");
  s.init_position_sigma = init.get<double>("position_sigma");
  s.init_velocity_sigma = init.get<double>("velocity_sigma");
  s.init_acc_bias_sigma = init.get<double>("acc_bias_sigma");
  s.init_gyro_bias_sigma = init.get<double>("gyro_bias_sigma");
  s.num_threads = threads;
  return s;
}

}  // namespace

Result<RunSummary> run_pipeline(const Config& pipeline, const ModuleHost& host, const RunOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto ms_since = [](Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); };

  std::error_code ec;
  std::filesystem::create_directories(options.output_dir, ec);
  if (ec) return Status::error(Status::Code::kIoError, options.output_dir + ": cannot create the output folder: " + ec.message());

  try {
  const Config run = with_defaults(pipeline["run"], find_section("run")->params);
  ModuleContext context;
  context.base_dir = pipeline.base_dir();
  context.output_dir = options.output_dir;
  context.num_threads = run.get<int>("threads");
  long max_frames = options.max_frames >= 0 ? options.max_frames : run.get<long>("max_frames");

  auto source = make_module<Source>(host, pipeline["source"], ModuleKind::kSource, "module", context);
  if (!source) return source.status();
  const SourceInfo info = (*source)->info();

  std::vector<std::pair<std::string, std::shared_ptr<Preprocessor>>> chain;
  const Config preprocess = pipeline["preprocess"];
  for (std::size_t i = 0; i < preprocess.size(); ++i) {
    auto stage = make_module<Preprocessor>(host, preprocess[i], ModuleKind::kPreprocess, "module", context);
    if (!stage) return stage.status();
    chain.emplace_back(instance_name(preprocess[i], "module"), std::move(*stage));
  }
  std::shared_ptr<RegistrationBackend> registration;
  if (pipeline.has("registration")) {
    auto backend = make_module<RegistrationBackend>(host, pipeline["registration"], ModuleKind::kRegistration, "module", context);
    if (!backend) return backend.status();
    registration = std::move(*backend);
  }
  std::vector<std::pair<std::string, std::shared_ptr<Sink>>> sinks;
  const Config sink_nodes = pipeline["sinks"];
  for (std::size_t i = 0; i < sink_nodes.size(); ++i) {
    auto sink = make_module<Sink>(host, sink_nodes[i], ModuleKind::kSink, "module", context);
    if (!sink) return sink.status();
    sinks.emplace_back(instance_name(sink_nodes[i], "module"), std::move(*sink));
  }
  std::vector<std::pair<std::string, std::shared_ptr<FactorPlugin>>> plugins;
  const Config factor_nodes = pipeline["factors"];
  for (std::size_t i = 0; i < factor_nodes.size(); ++i) {
    auto plugin = make_module<FactorPlugin>(host, factor_nodes[i], ModuleKind::kFactor, "plugin", context);
    if (!plugin) return plugin.status();
    plugins.emplace_back(instance_name(factor_nodes[i], "plugin"), std::move(*plugin));
  }

  Isometry3 T_imu_lidar = Isometry3::Identity();
  if (pipeline["extrinsics"].has("T_imu_lidar")) {
    auto T = parse_extrinsic(pipeline["extrinsics"]["T_imu_lidar"]);
    if (!T) return T.status();
    T_imu_lidar = *T;
  } else if (info.T_imu_lidar) {
    T_imu_lidar = *info.T_imu_lidar;
  }
  const Eigen::Matrix3f R_imu_lidar = T_imu_lidar.linear().cast<float>();
  const Eigen::Vector3f t_imu_lidar = T_imu_lidar.translation().cast<float>();

  spdlog::info("source: {}", info.description.empty() ? pipeline["source"]["module"].scalar() : info.description);

  // The estimator runs when there is a registration backend; the map when the mode uses one.
  const Config est_node = with_defaults(pipeline["estimator"], find_section("estimator")->params);
  const Config init_node = with_defaults(pipeline["init"], find_section("init")->params);
  const Config map_node = with_defaults(pipeline["map"], find_section("map")->params);
  std::unique_ptr<Estimator> estimator;
  std::shared_ptr<GlobalLocalizer> localizer;
  std::unique_ptr<GlobalInitializer> global_init;
  bool init_from_reference = false;
  // What a restarted estimator (re-localization) is made of.
  EstimatorSettings estimator_settings_used;
  std::shared_ptr<const TargetModel> estimator_map;
  std::shared_ptr<const MapFootprint> footprint;
  std::unique_ptr<GlobalInitializer> relocalizer;
  double relocalize_radius = 0.0;
  std::string map_path_used;  ///< the prior map's file, for the plot
  std::optional<PointCloud> map_cloud;  ///< its points, when the footprint, a global localizer or the plot needs them
  const auto make_estimator = [&](bool restart) {
    EstimatorSettings settings = estimator_settings_used;
    // A restart carries the lost estimator's velocity, which its IMU factors kept to centimetres
    // per second: the start's 0.5 m/s would let the position's uncertainty grow by that much a
    // second wherever the first frames do not pin it, and call the fresh estimate lost again.
    if (restart) settings.init_velocity_sigma = std::min(settings.init_velocity_sigma, 0.1);
    auto made = std::make_unique<Estimator>(settings, *registration, estimator_map);
    for (auto& [name, plugin] : plugins) made->add_plugin(plugin, name);
    if (footprint) made->set_map_footprint(footprint);
    return made;
  };
  if (registration) {
    const EstimatorSettings settings = estimator_settings(est_node, init_node, context.num_threads);
    std::shared_ptr<const TargetModel> map;
    // Odometry has no map factors, but a start without an initial pose still needs the map to
    // find where it is (the trajectory is then in the map's frame, comparable with the others).
    const bool global_start = !init_node.has("pose") && !init_node.get<bool>("from_reference") && pipeline.has("global");
    const std::string map_path = map_node.has("path") ? map_node.resolve_path(map_node.get<std::string>("path")) : info.map_path;
    map_path_used = map_path;
    if (settings.mode != "odometry" || global_start) {
      if (map_path.empty()) {
        if (settings.mode == "odometry") {
          return Status::error(Status::Code::kInvalidArgument,
                               "the global start (`global:` without init.pose) needs a prior map: set map.path, use a source "
                               "that has one, or give init.pose");
        }
        return Status::error(Status::Code::kInvalidArgument, "estimator mode '" + settings.mode +
                                                                 "' needs a prior map: set map.path, use a source that has one, "
                                                                 "or estimator.mode: odometry");
      }
      MapCacheOptions cache;
      cache.read_cache = cache.write_cache = map_node.get<bool>("cache");
      MapCacheReport report;
      auto target = load_or_build_map_target(*registration, map_path, nullptr, cache, &report);
      if (!target) return target.status();
      spdlog::info("map: {} ({} {}, {:.0f} ms{})", map_path, (*target)->size(), "cells", report.elapsed_ms,
                   report.loaded_from_cache ? ", from the cache" : "");
      if (!report.warning.empty()) spdlog::warn("map cache: {}", report.warning);
      map = *target;
    }
    estimator_settings_used = settings;
    estimator_map = settings.mode == "odometry" ? nullptr : map;
    // Re-localization is on wherever it can work: a map the estimator uses (not odometry mode)
    // and a `global:` localizer. Asked for explicitly without a localizer, it is an error;
    // odometry mode has nothing to re-localize against and runs without it.
    // (init_node carries the defaults, and yaml-cpp nodes share their data: a default is told by its location.)
    const bool relocalize_asked = init_node["relocalize"].location().file != "<default>";
    bool relocalize = init_node.get<bool>("relocalize");
    if (relocalize && !estimator_map) {
      if (relocalize_asked) spdlog::info("re-localization: off in {} mode (no map factors, never lost)", settings.mode);
      relocalize = false;
    }
    if (relocalize && !pipeline.has("global")) {
      if (relocalize_asked) {
        return Status::error(Status::Code::kInvalidArgument, init_node["relocalize"].location().to_string() +
                                                                 ": init.relocalize needs a `global:` localizer (bbs2d, bbs4d, ...)");
      }
      spdlog::info("re-localization: off (no `global:` localizer): a lost estimate stays lost");
      relocalize = false;
    }
    // The map's points, when the footprint (lost detection) or a global localizer needs them.
    const bool footprint_wanted = estimator_map && settings.lost_after > 0.0;
    if (footprint_wanted || ((global_start || relocalize) && map)) {
      auto read = read_point_cloud(map_path);
      if (!read) return read.status();
      map_cloud = std::move(*read);
    }
    if (footprint_wanted) {
      const auto t_footprint = Clock::now();
      footprint = std::make_shared<const MapFootprint>(MapFootprint::build(*map_cloud, est_node.get<double>("footprint_cell")));
      spdlog::info("map footprint: {} cells of {:.1f} m ({:.0f} ms); off the map there for {:.1f} s: lost", footprint->size(),
                   footprint->cell(), ms_since(t_footprint), settings.lost_after);
    }
    estimator = make_estimator(false);
    if ((global_start || relocalize) && map) {
      auto made = make_module<GlobalLocalizer>(host, pipeline["global"], ModuleKind::kGlobal, "module", context);
      if (!made) return made.status();
      localizer = std::move(*made);
      const auto t_map = Clock::now();
      if (Status s = localizer->set_map(*map_cloud, map_node.get<bool>("cache") ? map_path + ".global" : ""); !s) {
        return Status::error(s.code(), "global: " + s.message());
      }
      spdlog::info("global localizer: map prepared in {:.0f} ms", ms_since(t_map));
    }
    GlobalInitSettings g;
    g.gravity.imu = settings.imu;
    g.gravity.gravity = settings.gravity;
    g.gravity.num_threads = context.num_threads;
    g.gravity.window = init_node.get<double>("gravity_window");
    g.scan_span = init_node.get<double>("scan_span");
    g.max_scan_points = static_cast<std::size_t>(init_node.get<int>("max_scan_points"));
    g.max_hypotheses = static_cast<std::size_t>(init_node.get<int>("max_hypotheses"));
    g.min_inlier_fraction = init_node.get<double>("min_inlier_fraction");
    g.min_margin = init_node.get<double>("min_margin");
    g.surface_distance = init_node.get<double>("surface_distance");
    g.retry_interval = init_node.get<double>("retry_interval");
    g.map_gravity_sigma = init_node.get<double>("map_gravity_sigma");
    if (relocalize && localizer) {
      GlobalInitSettings r = g;
      if (init_node.get<double>("relocalize_span") > 0.0) r.scan_span = init_node.get<double>("relocalize_span");
      relocalizer = std::make_unique<GlobalInitializer>(r, *registration, map, *localizer);
      relocalizer->set_map_points(*map_cloud);
      relocalize_radius = init_node.get<double>("relocalize_radius");
      spdlog::info("re-localization: when tracking is lost, '{}' searches {}", pipeline["global"]["module"].scalar(),
                   relocalize_radius > 0.0 ? fmt::format("{:.0f} m around the estimate", relocalize_radius) : std::string("the whole map"));
    }
    InitialState initial;
    const std::vector<double> v0 = init_node.get<std::vector<double>>("velocity");
    initial.v_world = Vector3(v0[0], v0[1], v0[2]);
    if (init_node.has("pose")) {
      auto T = parse_extrinsic(init_node["pose"]);
      if (!T) return T.status();
      initial.T_world_imu = *T;
      estimator->set_initial_state(initial);
    } else if (init_node.get<bool>("from_reference")) {
      init_from_reference = true;
    } else if (global_start && map) {
      const std::vector<double> hint = init_node.has("hint") ? init_node.get<std::vector<double>>("hint") : std::vector<double>{};
      if (hint.size() == 3) {
        g.hint.has_position = true;
        g.hint.position = Vector3(hint[0], hint[1], 0.0);
        g.hint.radius = hint[2];
      } else if (!hint.empty()) {
        return Status::error(Status::Code::kInvalidArgument, init_node["hint"].location().to_string() + ": expected [x, y, radius]");
      }
      global_init = std::make_unique<GlobalInitializer>(g, *registration, map, *localizer);
      global_init->set_map_points(*map_cloud);
      spdlog::info("no initial pose: gravity estimation over {:.1f} s, then global localization with '{}'", g.gravity.window,
                   pipeline["global"]["module"].scalar());
    } else {
      spdlog::warn("no initial pose: set init.pose, init.from_reference, or a `global:` localizer (and a map); "
                   "frames are reported as initializing");
    }
  } else {
    spdlog::info("estimator: none (no registration section); scans are read and preprocessed only");
  }

  RunSummary summary;
  summary.output_dir = options.output_dir;
  summary.estimator = estimator ? estimator->settings().mode : "none";
  std::vector<double> preprocess_times, optimize_times, total_times;
  std::map<std::string, std::vector<double>> stage_times;
  std::vector<ReferencePose> reference, estimate;
  std::vector<TrackingStatus> estimate_status;  ///< of each estimated pose
  double first_stamp = 0.0, last_stamp = 0.0;
  bool any_event = false;
  ProgressBar progress(options.progress, info.num_scans, info.duration);
  StopSignalScope signals;
  const auto wall_start = Clock::now();
  Status stop_status;
  std::vector<bool> sink_ok(sinks.size(), true);

  std::optional<Scan> pending_scan;
  double pending_chain_ms = 0.0;
  // Re-localization: the last frames with their poses (the merged scan to search with) and the
  // last IMU samples (replayed into the restarted estimator).
  struct RecentFrame {
    PointCloudConstPtr cloud;
    FrameOutput output;
  };
  std::deque<RecentFrame> recent_frames;
  std::deque<ImuSample> recent_imu;
  double last_relocalization = -std::numeric_limits<double>::infinity();
  std::size_t failed_attempts = 0;  ///< in a row, while lost
  // A re-localization waiting for its confirmation: the verified pose and the estimate it replaced.
  struct Candidate {
    Isometry3 found, estimate;
  };
  std::optional<Candidate> candidate;
  const auto log_hypotheses = [](const GlobalInitAttempt& a) {
    for (const VerifiedHypothesis& h : a.hypotheses) {
      const Vector3 p = h.T_world_imu.translation();
      const Matrix3 R = h.T_world_imu.linear();
      spdlog::debug("  hypothesis x {:.2f} y {:.2f} z {:.2f} m, yaw {:.1f} deg: score {:.3f}, {:.1f}% inliers, "
                    "{:.1f}% on the surface, cost {:.3f} per inlier",
                    p.x(), p.y(), p.z(), std::atan2(R(1, 0), R(0, 0)) * 180.0 / M_PI, h.score, 100.0 * h.inlier_fraction,
                    100.0 * h.surface_fraction, h.cost_per_inlier);
    }
  };
  const auto relocalize_at = [&](std::uint64_t index, const PointCloud& cloud, const FrameOutput& lost) {
    ++summary.relocalization_attempts;
    std::vector<PosedCloud> frames;
    for (const RecentFrame& f : recent_frames) {
      if (f.output.status != TrackingStatus::kInitializing) frames.push_back(PosedCloud{f.cloud, f.output.T_world_imu});
    }
    GlobalSearchHint hint;
    if (relocalize_radius > 0.0) {
      hint.has_position = true;
      hint.position = Vector3(lost.T_world_imu.translation().x(), lost.T_world_imu.translation().y(), 0.0);
      hint.radius = relocalize_radius;
    }
    const std::optional<Isometry3> found = relocalizer->relocalize(frames, hint);
    const GlobalInitAttempt& a = relocalizer->last_attempt();
    // One verified place is not enough where rooms repeat: the same place must verify again at
    // the next attempt, where the estimator's own motion since then puts it (0.3 m, 3 deg).
    if (found) {
      const std::optional<Candidate> previous = candidate;
      candidate = Candidate{*found, lost.T_world_imu};
      bool confirmed = false;
      if (previous) {
        const Isometry3 expected = previous->found * previous->estimate.inverse() * lost.T_world_imu;
        const Isometry3 E = expected.inverse() * *found;
        confirmed = E.translation().norm() < 0.3 && Eigen::AngleAxisd(E.linear()).angle() < 3.0 * M_PI / 180.0;
      }
      if (!confirmed) {
        const Vector3 p = found->translation();
        spdlog::info("lost at {:.2f} s: re-localization attempt {} verified x {:.2f} y {:.2f}; waiting for it to verify again",
                     lost.stamp, summary.relocalization_attempts, p.x(), p.y());
        return;
      }
    } else {
      candidate.reset();
    }
    if (!found) {
      spdlog::warn("lost at {:.2f} s: re-localization attempt {} failed: {}", lost.stamp, summary.relocalization_attempts,
                   a.status.message());
      log_hypotheses(a);
      return;
    }
    // A fresh estimator from the verified pose; velocity and biases carried over (the velocity
    // turned with the correction), the last IMU samples replayed, this frame its first.
    InitialState state;
    state.T_world_imu = *found;
    state.v_world = found->linear() * lost.T_world_imu.linear().transpose() * lost.v_world;
    state.bias << lost.acc_bias, lost.gyro_bias;
    std::unique_ptr<Estimator> fresh = make_estimator(true);
    for (const ImuSample& sample : recent_imu) fresh->add_imu(sample);
    fresh->set_initial_state(state);
    if (auto first = fresh->add_frame(index, cloud); !first) {
      spdlog::warn("lost at {:.2f} s: the restarted estimator refused the frame: {}", lost.stamp, first.status().message());
      return;
    }
    estimator = std::move(fresh);
    recent_frames.clear();
    candidate.reset();
    ++summary.relocalizations;
    summary.relocalization_events.push_back(RunSummary::Relocalization{lost.stamp, *found, NAN});
    const Vector3 moved = found->translation() - lost.T_world_imu.translation();
    spdlog::info("re-localized at {:.2f} s (attempt {}): moved {:.2f} m (x {:+.2f} y {:+.2f} z {:+.2f}), {:.0f}% inliers; "
                 "search {:.0f} ms, refinement {:.0f} ms",
                 lost.stamp, summary.relocalization_attempts, moved.norm(), moved.x(), moved.y(), moved.z(),
                 100.0 * a.hypotheses.front().inlier_fraction, a.search_ms, a.refine_ms);
  };
  const auto process_frame = [&](std::uint64_t index, const PointCloudPtr& cloud_ptr, double chain_ms) {
    const PointCloud& cloud = *cloud_ptr;
    const auto frame_start = Clock::now();
    FrameOutput output;
    output.index = index;
    output.stamp = cloud.stamp;
    output.num_points = cloud.size();
    output.status = TrackingStatus::kInitializing;
    if (estimator) {
      auto result = estimator->add_frame(index, cloud);
      if (!result) {
        spdlog::warn("{}", result.status().message());
        ++summary.dropped_frames;
        return;
      }
      output = *result;
    }
    if (estimator) {
      stage_times["estimator: source model"].push_back(output.timings.model_ms);
      stage_times["estimator: pre-alignment"].push_back(output.timings.prealign_ms);
      stage_times["estimator: window solve"].push_back(output.timings.solve_ms);
      stage_times["estimator: covariance"].push_back(output.timings.covariance_ms);
      stage_times["estimator: marginalization"].push_back(output.timings.marginalize_ms);
    }
    output.timings.preprocess_ms += chain_ms;
    output.timings.total_ms = chain_ms + ms_since(frame_start);
    ++summary.frames;
    summary.points_out += cloud.size();
    ++summary.status_counts[to_string(output.status)];
    preprocess_times.push_back(output.timings.preprocess_ms);
    optimize_times.push_back(output.timings.optimize_ms);
    total_times.push_back(output.timings.total_ms);
    if (output.status != TrackingStatus::kInitializing) {
      estimate.push_back(ReferencePose{output.stamp, output.T_world_imu});
      estimate_status.push_back(output.status);
    }
    for (std::size_t k = 0; k < sinks.size(); ++k) {
      if (!sink_ok[k]) continue;
      if (Status s = sinks[k].second->write(output); !s) {
        spdlog::error("sink '{}': {}; it gets no more frames", sinks[k].first, s.message());
        sink_ok[k] = false;
      }
    }
    if (relocalizer && estimator) {
      // After a gap in the data (a kidnapping, a driver restart) the frames before it do not fit
      // with those after: the merged scan starts again.
      if (!recent_frames.empty() && output.stamp - recent_frames.back().output.stamp > estimator->settings().max_imu_gap) {
        recent_frames.clear();
      }
      recent_frames.push_back(RecentFrame{cloud_ptr, output});
      const GlobalInitSettings& g = relocalizer->settings();
      while (recent_frames.front().output.stamp < output.stamp - g.scan_span - 1e-6) recent_frames.pop_front();
      // Attempts back off while they keep failing (along a corridor every one is refused and each
      // costs seconds), to 2 x retry_interval (at 4 x the demo re-localized 8 s later, on its way
      // into unmapped rooms, and its fresh biases drifted 1.4 m there); a candidate waiting for
      // its confirmation is tried again at the next interval.
      if (output.status != TrackingStatus::kLost) failed_attempts = 0;
      const double retry = g.retry_interval * (candidate || failed_attempts < 3 ? 1.0 : 2.0);
      if (output.status == TrackingStatus::kLost && output.stamp - last_relocalization >= retry) {
        last_relocalization = output.stamp;
        ++failed_attempts;  // reset by the restart (a fresh estimator is not lost)
        relocalize_at(index, cloud, output);
      }
    }
  };

  // Deskewing: scans wait for the IMU to cover their sweep, then get a motion prediction.
  const bool deskewing = estimator && std::any_of(chain.begin(), chain.end(), [](const auto& stage) { return stage.second->uses_motion(); });
  if (deskewing) spdlog::info("deskewing: each scan with per-point times waits for the IMU to cover its sweep");
  constexpr std::size_t kMaxAwaitingScans = 3;
  bool end_of_stream = false;
  // Scans waiting for the IMU to cover their sweep, with the sweep's [first, last] point time.
  struct WaitingScan {
    Scan scan;
    std::pair<double, double> span;
  };
  std::deque<WaitingScan> awaiting_imu;
  double last_imu_stamp = -std::numeric_limits<double>::infinity();
  // The deskew module extrapolates (and warns) past the prediction itself; the prediction stays
  // close to its samples, which cover every sweep the pipeline hands out.
  ImuMotionSettings prediction_settings;
  prediction_settings.max_extrapolation = 0.005;
  if (estimator) prediction_settings.gravity_world = Vector3(0.0, 0.0, -estimator->settings().gravity);
  ImuMotionPrediction prediction(prediction_settings);
  bool prediction_warned = false;
  const auto handle_scan = [&](Scan& scan, const std::pair<double, double>& span) {
    const auto frame_start = Clock::now();
    PointCloud& cloud = *scan.cloud;
    PreprocessContext preprocess_context;
    if (deskewing && cloud.has_times()) {
      const Status s = estimator->predict_motion(span.first, span.second, prediction);
      if (s) {
        preprocess_context.motion = &prediction;
      } else if (!prediction_warned) {
        spdlog::warn("frame {}: no motion prediction for deskewing ({}); further ones are not reported", scan.index, s.message());
        prediction_warned = true;
      }
    }
    for (auto& [name, stage] : chain) {
      const auto stage_start = Clock::now();
      Status s = stage->process(cloud, preprocess_context);
      stage_times[name].push_back(ms_since(stage_start));
      if (!s) {
        spdlog::warn("frame {}: {} dropped it: {}", scan.index, name, s.message());
        ++summary.dropped_frames;
        return;
      }
    }
    const double chain_ms = ms_since(frame_start);
    if (global_init && !estimator->has_initial_state()) {
      const std::size_t attempts = global_init->attempts();
      const std::optional<InitialState> state = global_init->add_frame(cloud);
      if (global_init->attempts() != attempts) {
        const GlobalInitAttempt& a = global_init->last_attempt();
        summary.init_attempts = global_init->attempts();
        summary.init_compute_ms += a.gravity_ms + a.search_ms + a.refine_ms;
        if (state) {
          summary.init_verified = true;
          summary.init_stamp = a.stamp;
          summary.init_gravity_ms = a.gravity_ms;
          summary.init_search_ms = a.search_ms;
          summary.init_refine_ms = a.refine_ms;
          const Vector3 p = state->T_world_imu.translation();
          const Matrix3 R = state->T_world_imu.linear();  // ZYX Euler angles for the log
          const double deg = 180.0 / M_PI;
          spdlog::info("global initialization at {:.2f} s (attempt {}): x {:.2f} y {:.2f} z {:.2f} m, roll {:.2f} pitch {:.2f} "
                       "yaw {:.2f} deg, {:.0f}% inliers; gravity {:.0f} ms, search {:.0f} ms, refinement {:.0f} ms",
                       a.stamp, global_init->attempts(), p.x(), p.y(), p.z(), std::atan2(R(2, 1), R(2, 2)) * deg,
                       std::asin(std::clamp(-R(2, 0), -1.0, 1.0)) * deg, std::atan2(R(1, 0), R(0, 0)) * deg,
                       100.0 * a.hypotheses.front().inlier_fraction, a.gravity_ms, a.search_ms, a.refine_ms);
          const Vector3 b0 = a.window_bias.acc, b1 = a.bias.acc;
          spdlog::info("  the map's gravity direction is {:.2f} deg from the window's; accelerometer bias [{:.3f} {:.3f} {:.3f}] "
                       "-> [{:.3f} {:.3f} {:.3f}] m/s^2",
                       a.map_gravity_deg, b0.x(), b0.y(), b0.z(), b1.x(), b1.y(), b1.z());
          if (a.map_gravity_deg > 3.0) {
            spdlog::warn("the map's gravity direction is {:.1f} deg from the IMU's: is the map's z axis up? (the global "
                         "localizers and the start assume a gravity-aligned map)",
                         a.map_gravity_deg);
          }
          estimator->set_initial_state(*state);
        } else {
          spdlog::warn("global initialization at {:.2f} s (attempt {}) failed: {}; retrying", a.stamp, global_init->attempts(),
                       a.status.message());
          log_hypotheses(a);
        }
      }
    }
    if (estimator && init_from_reference && !estimator->has_initial_state()) {
      // Its reference pose comes right after the scan: wait for it.
      pending_scan = scan;
      pending_chain_ms = chain_ms;
      return;
    }
    process_frame(scan.index, scan.cloud, chain_ms);
    progress.update(summary.frames, last_stamp - first_stamp);
  };

  while (!g_stop_requested.load()) {
    if (max_frames >= 0 && static_cast<long>(summary.frames + summary.dropped_frames) >= max_frames) break;
    Event event;
    Status status = (*source)->next(event);
    if (status.code() == Status::Code::kEndOfStream) {
      end_of_stream = true;
      break;
    }
    if (!status) {
      stop_status = status;
      break;
    }
    const double stamp = stamp_of(event);
    if (!any_event) first_stamp = stamp;
    any_event = true;
    last_stamp = std::max(last_stamp, stamp);

    if (auto* imu = std::get_if<ImuSample>(&event)) {
      ++summary.imu_samples;
      if (global_init && !estimator->has_initial_state()) global_init->add_imu(*imu);
      if (global_init && global_init->acc_scale() > 0.0 && global_init->acc_scale() != 1.0) imu->acc *= global_init->acc_scale();
      if (estimator) estimator->add_imu(*imu);
      if (relocalizer) {
        recent_imu.push_back(*imu);
        while (recent_imu.front().stamp < imu->stamp - 2.0) recent_imu.pop_front();
      }
      last_imu_stamp = std::max(last_imu_stamp, imu->stamp);
      while (!awaiting_imu.empty() && awaiting_imu.front().span.second <= last_imu_stamp) {
        handle_scan(awaiting_imu.front().scan, awaiting_imu.front().span);
        awaiting_imu.pop_front();
      }
    } else if (auto* ref = std::get_if<ReferencePose>(&event)) {
      ++summary.reference_poses;
      reference.push_back(*ref);
      if (estimator && init_from_reference && !estimator->has_initial_state()) {
        InitialState initial;
        initial.T_world_imu = ref->T_world_imu;
        const std::vector<double> v0 = init_node.get<std::vector<double>>("velocity");
        initial.v_world = Vector3(v0[0], v0[1], v0[2]);
        estimator->set_initial_state(initial);
        if (pending_scan && std::abs(pending_scan->cloud->stamp - ref->stamp) < 1e-6) {
          process_frame(pending_scan->index, pending_scan->cloud, pending_chain_ms);
        }
        pending_scan.reset();
      }
    } else if (auto* aux = std::get_if<AuxMeasurement>(&event)) {
      ++summary.aux_measurements;
      if (estimator) estimator->add_measurement(*aux);
    } else if (auto* scan = std::get_if<Scan>(&event)) {
      PointCloud& cloud = *scan->cloud;
      summary.points_in += cloud.size();
      for (Eigen::Vector3f& p : cloud.points) p = R_imu_lidar * p + t_imu_lidar;
      // A deskewing chain needs the IMU over the whole sweep: the scan waits for it (in order).
      const std::pair<double, double> span = deskewing ? sweep_span(cloud) : std::make_pair(cloud.stamp, cloud.stamp);
      if (!awaiting_imu.empty() || (deskewing && cloud.has_times() && span.second > last_imu_stamp)) {
        awaiting_imu.push_back({*scan, span});
        // The IMU stopped (or never came): do not hold scans for ever.
        while (awaiting_imu.size() > kMaxAwaitingScans) {
          handle_scan(awaiting_imu.front().scan, awaiting_imu.front().span);
          awaiting_imu.pop_front();
        }
      } else {
        handle_scan(*scan, span);
      }
    }
  }
  if (end_of_stream) {
    for (WaitingScan& waiting : awaiting_imu) handle_scan(waiting.scan, waiting.span);  // the last sweeps, with what IMU there is
  }
  awaiting_imu.clear();
  progress.finish();
  if (g_stop_requested.load()) spdlog::warn("stopped by a signal after {} frames", summary.frames);

  for (auto& [name, sink] : sinks) {
    if (Status s = sink->finish(); !s) spdlog::error("sink '{}': {}", name, s.message());
  }
  summary.wall_time = std::chrono::duration<double>(Clock::now() - wall_start).count();
  summary.data_duration = any_event ? last_stamp - first_stamp : 0.0;
  summary.real_time_factor = summary.wall_time > 0.0 ? summary.data_duration / summary.wall_time : 0.0;
  summary.preprocess_ms = TimingStats::of(preprocess_times);
  summary.optimize_ms = TimingStats::of(optimize_times);
  summary.total_ms = TimingStats::of(total_times);
  for (auto& [name, times] : stage_times) summary.stage_ms[name] = TimingStats::of(times);
  if (estimator) {
    const EstimatorStats stats = estimator->stats();
    summary.backend_evaluations = stats.backend_evaluations;
    summary.marginalized_frames = stats.marginalized;
  }
  if (!reference.empty()) {
    // The source's reference next to the estimate, for `tether eval reference.tum trajectory.tum --plot`.
    const std::string path = (std::filesystem::path(options.output_dir) / "reference.tum").string();
    std::ofstream ref_out(path);
    for (const ReferencePose& p : reference) ref_out << format_tum(p.stamp, p.T_world_imu) << "\n";
    if (!ref_out) spdlog::warn("{}: cannot write the reference trajectory", path);
  }
  if (!reference.empty() && !estimate.empty()) {
    EvalSettings eval;
    eval.compute_rpe = false;
    eval.association.max_diff_s = 0.02;
    auto report = evaluate_trajectories(reference, estimate, eval);
    if (report) {
      summary.evaluated = true;
      summary.evaluated_poses = report->ape.translation.count;
      summary.ate_rmse = report->ape.translation.rmse;
      summary.ate_mean = report->ape.translation.mean;
      summary.ate_std = report->ape.translation.std;
      summary.ate_median = report->ape.translation.median;
      summary.ate_max = report->ape.translation.max;
      summary.rotation_rmse_deg = report->ape.rotation_deg.rmse;
      summary.corruptions = report->corruption.count;
      summary.time_corrupted = report->corruption.time_corrupted_s;
      std::vector<TrackingStatus> statuses;
      for (std::size_t k : report->association.est_indices) statuses.push_back(estimate_status[k]);
      summary.integrity = evaluate_integrity(report->stamps, report->ape.translation_m, statuses);
      summary.integrity_evaluated = true;
      for (RunSummary::Relocalization& r : summary.relocalization_events) {
        const auto near = std::min_element(reference.begin(), reference.end(), [&](const ReferencePose& a, const ReferencePose& b) {
          return std::abs(a.stamp - r.stamp) < std::abs(b.stamp - r.stamp);
        });
        if (std::abs(near->stamp - r.stamp) > eval.association.max_diff_s) continue;
        const Isometry3 E = near->T_world_imu.inverse() * r.T_world_imu;
        r.error_m = E.translation().norm();
        const double angle = Eigen::AngleAxisd(E.linear()).angle();
        if (r.error_m > 1.0 || angle > 5.0 * M_PI / 180.0) ++summary.wrong_relocalizations;
      }
      if (options.plot) {
        PlotSettings plot;
        plot.title = info.description.empty() ? std::string("tether run") : info.description;
        plot.est_label = "tether";
        plot.est_status = statuses;
        if (!map_cloud && !map_path_used.empty()) {
          if (auto read = read_point_cloud(map_path_used)) map_cloud = std::move(*read);
        }
        if (map_cloud) plot.map = &*map_cloud;
        // Challenge intervals shipped beside the source's map (the simulator and dataset folders).
        const std::filesystem::path intervals_path = std::filesystem::path(map_path_used).parent_path() / "intervals.csv";
        if (!map_path_used.empty() && std::filesystem::exists(intervals_path)) {
          if (auto intervals = read_challenge_intervals(intervals_path.string())) plot.intervals = std::move(*intervals);
        }
        const std::string path = (std::filesystem::path(options.output_dir) / "plot.png").string();
        if (Status s = write_eval_plot(path, *report, plot); s) {
          summary.plot_path = path;
        } else {
          spdlog::warn("plot: {}", s.message());
        }
      }
    } else {
      spdlog::warn("evaluation against the reference: {}", report.status().message());
    }
  }

  const std::string summary_path = (std::filesystem::path(options.output_dir) / "summary.json").string();
  std::ofstream out(summary_path);
  out << summary.to_json() << "\n";
  if (!out) spdlog::error("{}: cannot write the summary", summary_path);
  if (!stop_status) return stop_status;
  return summary;
  } catch (const ConfigError& e) {
    return Status::error(Status::Code::kInvalidArgument, e.what());
  }
}

}  // namespace tether
