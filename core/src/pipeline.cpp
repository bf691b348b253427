// The pipeline description: its sections and their parameters, loading with `--set` overrides,
// and the check of a whole pipeline before it runs (run.cpp runs it).
#include <tether/engine/estimator/estimator.hpp>
#include <tether/engine/estimator/global_init.hpp>
#include <tether/engine/session.hpp>
#include <tether/log.hpp>
#include <tether/engine/pipeline.hpp>
#include <tether/engine/pipeline_settings.hpp>
#include <tether/pose_config.hpp>

#include "pipeline_parts.hpp"

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

namespace tether {

using detail::find_section;
using detail::instance_name;

namespace {

using Table = SettingsTable<PipelineSettings>;
using P = PipelineSettings;
using E = EstimatorSettings;
using G = GlobalInitSettings;

Table extrinsics_table() {
  Table t;
  t.add("T_imu_lidar", "m, rad",
        "lidar pose in the IMU frame: [x, y, z, roll, pitch, yaw] or [x, y, z, qx, qy, qz, qw]; "
        "default: what the source says, else identity",
        &P::T_imu_lidar);
  return t;
}

Table map_table() {
  Table t;
  t.add_input_path("path", "prior map (PCD or PLY, world frame, z up); default: the source's map", &P::map, &P::Map::path);
  t.add("cache", "", "keep the registration model of the map in a cache file next to it", &P::map, &P::Map::cache);
  return t;
}

Table estimator_table() {
  Table t;
  const auto est = &P::estimator;
  t.add_enum("mode",
             std::vector<std::pair<std::string, EstimatorMode>>{
                 {"tight", EstimatorMode::kTight}, {"odometry", EstimatorMode::kOdometry}, {"decoupled", EstimatorMode::kDecoupled}},
             "tight: the paper; odometry: no map factors; decoupled: scan-to-map + IMU prediction only", est, &E::mode);
  t.add("window", "s", "frames older than this are marginalized", est, &E::window).range(0.0, 60.0);
  t.add("scan_to_scan", "", "N_pre: scan-to-scan factors from the newest frame to its predecessors", est, &E::scan_to_scan)
      .range(0, 20);
  t.add("imu.acc_noise", "m/s^2/sqrt(Hz)", "accelerometer white noise density", est, &E::imu, &ImuNoiseSettings::acc_noise)
      .range(1e-6, 10.0);
  t.add("imu.gyro_noise", "rad/s/sqrt(Hz)", "gyro white noise density", est, &E::imu, &ImuNoiseSettings::gyro_noise)
      .range(1e-7, 1.0);
  t.add("imu.acc_bias_random_walk", "m/s^3/sqrt(Hz)", "accelerometer bias random walk", est, &E::imu,
        &ImuNoiseSettings::acc_bias_random_walk)
      .range(1e-8, 1.0);
  t.add("imu.gyro_bias_random_walk", "rad/s^2/sqrt(Hz)", "gyro bias random walk", est, &E::imu,
        &ImuNoiseSettings::gyro_bias_random_walk)
      .range(1e-9, 1.0);
  t.add("gravity", "m/s^2", "gravity magnitude (along -z of the map)", est, &E::gravity).range(9.0, 10.5);
  using R = RegistrationFactorSettings;
  t.add("registration.weight", "", "scales every registration factor against the IMU", est, &E::registration, &R::weight)
      .range(1e-6, 1e6);
  t.add("registration.relinearize_rotation", "rad",
        "re-evaluate a registration factor when its relative pose rotated more than this", est, &E::registration,
        &R::relinearize_rotation)
      .range(0.0, 1.0);
  t.add("registration.relinearize_translation", "m", "... or moved more than this", est, &E::registration,
        &R::relinearize_translation)
      .range(0.0, 10.0);
  t.add("registration.eigen_floor", "", "Hessian directions with eigenvalue below this times the largest are left to the IMU",
        est, &E::registration, &R::eigen_floor)
      .range(0.0, 1.0);
  t.add("max_iterations", "", "Levenberg-Marquardt iterations per frame", est, &E::max_iterations).range(1, 100);
  t.add("solve_rounds", "", "solves per frame, registration factors relinearized before each", est, &E::solve_rounds)
      .range(1, 20);
  t.add("relinearize_in_solver", "",
        "re-evaluate registration factors inside the solver whenever they move (more backend calls)", est,
        &E::relinearize_in_solver);
  t.add("prealign", "", "register the newest frame alone (to the map, else the previous frame) before the window solve", est,
        &E::prealign);
  t.add("prealign_iterations", "", "iterations of that alignment", est, &E::prealign_iterations).range(1, 100);
  t.add("prealign_max_rotation", "rad", "a larger correction of the IMU prediction is not trusted", est,
        &E::prealign_max_rotation)
      .range(0.0, 3.2);
  t.add("prealign_max_translation", "m", "... nor a larger shift", est, &E::prealign_max_translation).range(0.0, 100.0);
  t.add("max_solver_time", "s", "solver time budget per frame", est, &E::max_solver_time).range(1e-3, 10.0);
  t.add("min_points", "", "fewer points after preprocessing: no registration factors", est, &E::min_points)
      .range(0, 1000000);
  t.add("off_map_inlier_fraction", "", "map inliers / points below this: tracking off map", est, &E::off_map_inlier_fraction)
      .range(0.0, 1.0);
  t.add("lost_after", "s", "off the map this long where the map has been mapped (its footprint): lost (0: never)", est,
        &E::lost_after)
      .range(0.0, 3600.0);
  t.add("footprint_cell", "m", "cells of the map's footprint (seen from above) for `lost`", &P::footprint_cell)
      .range(0.1, 100.0);
  t.add("on_map_sigma", "m",
        "integrity: a larger standard deviation of the position (the window's marginal covariance) is not "
        "tracking_on_map but degraded",
        est, &E::on_map_sigma)
      .range(0.0, 100.0);
  t.add("lost_sigma", "m", "integrity: a larger one is lost until re-localized (0: never)", est, &E::lost_sigma)
      .range(0.0, 1000.0);
  t.add("integrity_acceleration", "m/s^2",
        "integrity: unmodelled acceleration error while no registration constrains a horizontal direction "
        "(adds 0.5 a t^2 to the position's uncertainty)",
        est, &E::integrity_acceleration)
      .range(0.0, 10.0);
  t.add("integrity_drift", "", "integrity: odometry drift per distance travelled off the map", est, &E::integrity_drift)
      .range(0.0, 1.0);
  t.add("integrity_speed", "m/s", "integrity: how fast the sensor may have moved during an IMU gap", est,
        &E::integrity_speed)
      .range(0.0, 100.0);
  t.add("integrity_ratio", "",
        "integrity: weakest / strongest horizontal registration information below this leaves a direction unconstrained", est,
        &E::integrity_ratio)
      .range(0.0, 1.0);
  t.add("degenerate_ratio", "", "smallest / largest registration Hessian eigenvalue below this: degraded", est,
        &E::degenerate_ratio)
      .range(0.0, 1.0);
  t.add("unmodelled_rotation_sigma", "rad",
        "added on each rotation axis of the reported pose covariance: registration error the window does not model", est,
        &E::unmodelled_rotation_sigma)
      .range(0.0, 1.0);
  t.add("unmodelled_position_sigma", "m",
        "added on each position axis of the reported pose covariance: registration error the window does not model", est,
        &E::unmodelled_position_sigma)
      .range(0.0, 10.0);
  t.add("max_imu_gap", "s", "longer IMU gaps get no IMU factor: the pose is held loosely (and lost: integrity_speed)", est,
        &E::max_imu_gap)
      .range(0.0, 100.0);
  return t;
}

Table init_table() {
  Table t;
  const auto est = &P::estimator;
  const auto init = &P::init;
  const auto global = &P::global;
  using I = PipelineSettings::Init;
  t.add("pose", "m", "initial T_world_imu: [x, y, z, qx, qy, qz, qw] or [x, y, z, roll, pitch, yaw] (rad)", init, &I::pose);
  t.add("from_reference", "", "start from the source's first reference pose (simulation, evaluation)", init,
        &I::from_reference);
  t.add("velocity", "m/s", "initial velocity in the world", init, &I::velocity).size(3);
  t.add("rotation_sigma", "rad", "prior on the initial rotation", est, &E::init_rotation_sigma).range(1e-6, 10.0);
  t.add("position_sigma", "m", "prior on the initial position", est, &E::init_position_sigma).range(1e-6, 1000.0);
  t.add("velocity_sigma", "m/s", "prior on the initial velocity", est, &E::init_velocity_sigma).range(1e-6, 100.0);
  t.add("acc_bias_sigma", "m/s^2", "prior on the initial accelerometer bias", est, &E::init_acc_bias_sigma).range(1e-6, 10.0);
  t.add("gyro_bias_sigma", "rad/s", "prior on the initial gyro bias", est, &E::init_gyro_bias_sigma).range(1e-7, 1.0);
  t.add("gravity_window", "s", "global start: frames of LiDAR odometry + IMU for gravity and IMU state", global, &G::gravity,
        &GravityInitSettings::window)
      .range(0.3, 30.0);
  t.add("scan_span", "s", "global start: the window's last frames merged into the scan that is searched", global,
        &G::scan_span)
      .range(0.0, 30.0);
  t.add("max_scan_points", "",
        "global start: that scan is thinned to at most this many points (regular stride) for search and refinement", global,
        &G::max_scan_points)
      .range(1000, 10000000);
  t.add("max_hypotheses", "", "global start: hypotheses refined and verified", global, &G::max_hypotheses).range(1, 100);
  t.add("min_inlier_fraction", "", "global start: a refined hypothesis keeps this share of the scan on the map", global,
        &G::min_inlier_fraction)
      .range(0.0, 1.0);
  t.add("min_margin", "", "global start: ... and this much more of it on the map's surface than the best distinct place",
        global, &G::min_margin)
      .range(0.0, 1.0);
  t.add("min_pinned_ratio", "",
        "global start: ... and registration must pin its horizontal position, the weakest direction's information "
        "at least this share of the strongest's (a featureless corridor pins one)",
        global, &G::min_pinned_ratio)
      .range(0.0, 1.0);
  t.add("pinned_span", "s", "global start: ... from the last this many seconds of frames", global, &G::pinned_span)
      .range(0.0, 60.0);
  t.add("surface_distance", "m",
        "global start: a point is on the map's surface when a map point shares its voxel of this edge, or a "
        "neighbouring one; the margin is then taken on that share (0: on the inlier fraction)",
        global, &G::surface_distance)
      .range(0.0, 2.0);
  t.add("retry_interval", "s", "global start: time between attempts while nothing verifies", global, &G::retry_interval)
      .range(0.0, 60.0);
  t.add("map_gravity_sigma", "rad",
        "global start: velocity and biases are estimated again with the verified pose's gravity direction held "
        "this tightly (0: the window's own)",
        global, &G::map_gravity_sigma)
      .range(0.0, 1.0);
  t.add("hint", "m", "global start: [x, y, radius]: search only there", init, &I::hint);
  t.add("relocalize", "",
        "when tracking is `lost`, search with the `global:` localizer near the estimate and restart there "
        "(applies with a map and a `global:` localizer; off in odometry mode)",
        init, &I::relocalize);
  t.add("relocalize_span", "s",
        "re-localization: the last frames (since the last gap in the data) merged into the scan searched "
        "(0: init.scan_span)",
        init, &I::relocalize_span)
      .range(0.0, 120.0);
  t.add("relocalize_radius", "m", "re-localization: search this far around the lost estimate (0: the whole map)", init,
        &I::relocalize_radius)
      .range(0.0, 1e6);
  return t;
}

Table run_table() {
  Table t;
  t.add("threads", "", "threads modules may use for their parallel work", &P::run, &P::Run::threads).range(1, 256);
  t.add("max_frames", "", "stop after this many scans; -1 for all", &P::run, &P::Run::max_frames).at_least(-1);
  return t;
}

Table live_table() {
  Table t;
  t.add("scan_timeout", "s", "IMU time without a scan after which frames say no_scans (again every scan_timeout; 0: never)",
        &P::live, &LiveSettings::scan_timeout)
      .range(0.0, 3600.0);
  t.add("backward_tolerance", "s",
        "a scan or IMU sample older than its stream's last by more than this resets the session and starts over", &P::live,
        &LiveSettings::backward_tolerance)
      .range(0.001, 1e6);
  return t;
}

// The core sections, in the order they are read (and documented among the others).
const std::vector<std::pair<std::string, Table>>& core_tables() {
  static const std::vector<std::pair<std::string, Table>> tables = {
      {"extrinsics", extrinsics_table()}, {"map", map_table()}, {"estimator", estimator_table()},
      {"init", init_table()},             {"run", run_table()}, {"live", live_table()},
  };
  return tables;
}

PipelineSection module_section(const std::string& key, PipelineSection::Shape shape, ModuleKind kind, const std::string& doc) {
  PipelineSection s;
  s.key = key;
  s.shape = shape;
  s.kind = kind;
  s.doc = doc;
  return s;
}

PipelineSection core_section(const std::string& key, const std::string& doc) {
  PipelineSection s;
  s.key = key;
  s.doc = doc;
  s.params = core_section_table(key)->table();
  return s;
}

std::vector<PipelineSection> make_sections() {
  using Shape = PipelineSection::Shape;
  std::vector<PipelineSection> sections;
  sections.push_back(module_section("source", Shape::kModule, ModuleKind::kSource, "where scans and IMU samples come from"));
  sections.back().required = true;
  sections.push_back(core_section("extrinsics", "sensor extrinsics"));
  sections.push_back(module_section("preprocess", Shape::kModuleList, ModuleKind::kPreprocess,
                                    "the chain every scan goes through, in order (points in the IMU frame)"));
  sections.push_back(core_section("map", "the prior map"));
  sections.push_back(module_section("registration", Shape::kModule, ModuleKind::kRegistration,
                                    "the registration backend of every registration factor"));
  sections.push_back(core_section("estimator", "the sliding-window estimator"));
  sections.push_back(core_section("init", "how the estimator starts"));
  sections.push_back(module_section("global", Shape::kModule, ModuleKind::kGlobal,
                                    "global localizer for a start without init.pose (bbs2d, bbs4d, ...)"));
  sections.push_back(module_section("factors", Shape::kModuleList, ModuleKind::kFactor,
                                    "factor plugins: extra constraints in the sliding window"));
  sections.back().module_key = "plugin";
  sections.push_back(module_section("sinks", Shape::kModuleList, ModuleKind::kSink, "where the output frames go"));
  sections.push_back(core_section("run", "how the run is executed"));
  sections.push_back(core_section("live", "faults of a live stream: a silent lidar, stamps that jump back"));
  return sections;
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

}  // namespace

const std::vector<PipelineSection>& pipeline_sections() {
  static const std::vector<PipelineSection> sections = make_sections();
  return sections;
}

Result<Config> load_pipeline(const std::string& path, const std::vector<std::string>& overrides,
                             std::vector<Diagnostic>& problems) {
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
    try {
      apply_overrides(config, {assignment});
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
      case PipelineSection::Shape::kCoreParams: validate(node, section->params, ValidationOptions{}, out); break;
      case PipelineSection::Shape::kModule: check_module_instance(node, *section, host, cache, out); break;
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
  // Poses: what the session builder parses later, checked here so that `tether check` says it.
  for (const auto& [section, key] : {std::pair<const char*, const char*>{"extrinsics", "T_imu_lidar"}, {"init", "pose"}}) {
    if (!pipeline.has(section) || !pipeline[section].has(key)) continue;
    try {
      pose_from_config(pipeline[section][key]);
    } catch (const ConfigError& e) {
      // A value that is not a list of numbers was reported with the section's other keys.
      if (pipeline[section][key].is_sequence()) out.push_back({e.where(), e.reason()});
    }
  }
  if (pipeline.has("init") && pipeline["init"].has("hint")) {
    const Config node = pipeline["init"]["hint"];
    if (node.is_sequence() && node.size() != 3) {
      out.push_back({node.location(), "expected [x, y, radius] (3 numbers), got " + std::to_string(node.size())});
    }
  }
  return out;
}

namespace detail {

const PipelineSection* find_section(const std::string& key) {
  for (const PipelineSection& s : pipeline_sections()) {
    if (s.key == key) return &s;
  }
  return nullptr;
}

std::string instance_name(const Config& node, const std::string& module_key) {
  if (node.has("name") && node["name"].is_scalar()) return node["name"].scalar();
  return node[module_key].scalar();
}

}  // namespace detail

const SettingsTable<PipelineSettings>* core_section_table(const std::string& key) {
  for (const auto& [name, table] : core_tables()) {
    if (name == key) return &table;
  }
  return nullptr;
}

Result<PipelineSettings> read_pipeline_settings(const Config& pipeline) {
  PipelineSettings settings;
  for (const auto& [key, table] : core_tables()) {
    if (Status s = table.read(pipeline[key], settings); !s) return s;
  }
  return settings;
}

}  // namespace tether
