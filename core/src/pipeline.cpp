// The pipeline description: its sections and their parameters, loading with `--set` overrides,
// and the check of a whole pipeline before it runs (run.cpp runs it).
#include <tether/engine/estimator/estimator.hpp>
#include <tether/engine/estimator/global_init.hpp>
#include <tether/engine/session.hpp>
#include <tether/log.hpp>
#include <tether/engine/pipeline.hpp>

#include "pipeline_parts.hpp"

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

namespace tether {

using detail::find_section;
using detail::instance_name;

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
    t.add_int("scan_to_scan", d.scan_to_scan, "", "N_pre: scan-to-scan factors from the newest frame to its predecessors")
        .range(0, 20);
    t.add_double("imu.acc_noise", d.imu.acc_noise, "m/s^2/sqrt(Hz)", "accelerometer white noise density").range(1e-6, 10.0);
    t.add_double("imu.gyro_noise", d.imu.gyro_noise, "rad/s/sqrt(Hz)", "gyro white noise density").range(1e-7, 1.0);
    t.add_double("imu.acc_bias_random_walk", d.imu.acc_bias_random_walk, "m/s^3/sqrt(Hz)", "accelerometer bias random walk")
        .range(1e-8, 1.0);
    t.add_double("imu.gyro_bias_random_walk", d.imu.gyro_bias_random_walk, "rad/s^2/sqrt(Hz)", "gyro bias random walk")
        .range(1e-9, 1.0);
    t.add_double("gravity", d.gravity, "m/s^2", "gravity magnitude (along -z of the map)").range(9.0, 10.5);
    t.add_double("registration.weight", d.registration.weight, "", "scales every registration factor against the IMU")
        .range(1e-6, 1e6);
    t.add_double("registration.relinearize_rotation", d.registration.relinearize_rotation, "rad",
                 "re-evaluate a registration factor when its relative pose rotated more than this")
        .range(0.0, 1.0);
    t.add_double("registration.relinearize_translation", d.registration.relinearize_translation, "m",
                 "... or moved more than this")
        .range(0.0, 10.0);
    t.add_double("registration.eigen_floor", d.registration.eigen_floor, "",
                 "Hessian directions with eigenvalue below this times the largest are left to the IMU")
        .range(0.0, 1.0);
    t.add_int("max_iterations", d.max_iterations, "", "Levenberg-Marquardt iterations per frame").range(1, 100);
    t.add_int("solve_rounds", d.solve_rounds, "", "solves per frame, registration factors relinearized before each").range(1, 20);
    t.add_bool("relinearize_in_solver", d.relinearize_in_solver,
               "re-evaluate registration factors inside the solver whenever they move (more backend calls)");
    t.add_bool("prealign", d.prealign,
               "register the newest frame alone (to the map, else the previous frame) before the window solve");
    t.add_int("prealign_iterations", d.prealign_iterations, "", "iterations of that alignment").range(1, 100);
    t.add_double("prealign_max_rotation", d.prealign_max_rotation, "rad",
                 "a larger correction of the IMU prediction is not trusted")
        .range(0.0, 3.2);
    t.add_double("prealign_max_translation", d.prealign_max_translation, "m", "... nor a larger shift").range(0.0, 100.0);
    t.add_double("max_solver_time", d.max_solver_time, "s", "solver time budget per frame").range(1e-3, 10.0);
    t.add_int("min_points", d.min_points, "", "fewer points after preprocessing: no registration factors").range(0, 1000000);
    t.add_double("off_map_inlier_fraction", d.off_map_inlier_fraction, "", "map inliers / points below this: tracking off map")
        .range(0.0, 1.0);
    t.add_double("lost_after", d.lost_after, "s",
                 "off the map this long where the map has been mapped (its footprint): lost (0: never)")
        .range(0.0, 3600.0);
    t.add_double("footprint_cell", 1.0, "m", "cells of the map's footprint (seen from above) for `lost`").range(0.1, 100.0);
    t.add_double("on_map_sigma", d.on_map_sigma, "m",
                 "integrity: a larger standard deviation of the position (the window's marginal covariance) is not "
                 "tracking_on_map but degraded")
        .range(0.0, 100.0);
    t.add_double("lost_sigma", d.lost_sigma, "m", "integrity: a larger one is lost until re-localized (0: never)")
        .range(0.0, 1000.0);
    t.add_double("integrity_acceleration", d.integrity_acceleration, "m/s^2",
                 "integrity: unmodelled acceleration error while no registration constrains a horizontal direction "
                 "(adds 0.5 a t^2 to the position's uncertainty)")
        .range(0.0, 10.0);
    t.add_double("integrity_drift", d.integrity_drift, "", "integrity: odometry drift per distance travelled off the map")
        .range(0.0, 1.0);
    t.add_double("integrity_speed", d.integrity_speed, "m/s", "integrity: how fast the sensor may have moved during an IMU gap")
        .range(0.0, 100.0);
    t.add_double("integrity_ratio", d.integrity_ratio, "",
                 "integrity: weakest / strongest horizontal registration information below this leaves a direction unconstrained")
        .range(0.0, 1.0);
    t.add_double("degenerate_ratio", d.degenerate_ratio, "",
                 "smallest / largest registration Hessian eigenvalue below this: degraded")
        .range(0.0, 1.0);
    t.add_double("unmodelled_rotation_sigma", d.unmodelled_rotation_sigma, "rad",
                 "added on each rotation axis of the reported pose covariance: registration error the window does not model")
        .range(0.0, 1.0);
    t.add_double("unmodelled_position_sigma", d.unmodelled_position_sigma, "m",
                 "added on each position axis of the reported pose covariance: registration error the window does not model")
        .range(0.0, 10.0);
    t.add_double("max_imu_gap", d.max_imu_gap, "s",
                 "longer IMU gaps get no IMU factor: the pose is held loosely (and lost: integrity_speed)")
        .range(0.0, 100.0);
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
    t.add_double("gravity_window", g.gravity.window, "s",
                 "global start: frames of LiDAR odometry + IMU for gravity and IMU state")
        .range(0.3, 30.0);
    t.add_double("scan_span", g.scan_span, "s", "global start: the window's last frames merged into the scan that is searched")
        .range(0.0, 30.0);
    t.add_int("max_scan_points", static_cast<int>(g.max_scan_points), "",
              "global start: that scan is thinned to at most this many points (regular stride) for search and refinement")
        .range(1000, 10000000);
    t.add_int("max_hypotheses", static_cast<int>(g.max_hypotheses), "", "global start: hypotheses refined and verified")
        .range(1, 100);
    t.add_double("min_inlier_fraction", g.min_inlier_fraction, "",
                 "global start: a refined hypothesis keeps this share of the scan on the map")
        .range(0.0, 1.0);
    t.add_double("min_margin", g.min_margin, "",
                 "global start: ... and this much more of it on the map's surface than the best distinct place")
        .range(0.0, 1.0);
    t.add_double("min_pinned_ratio", g.min_pinned_ratio, "",
                 "global start: ... and registration must pin its horizontal position, the weakest direction's information "
                 "at least this share of the strongest's (a featureless corridor pins one)")
        .range(0.0, 1.0);
    t.add_double("pinned_span", g.pinned_span, "s", "global start: ... from the last this many seconds of frames")
        .range(0.0, 60.0);
    t.add_double("surface_distance", g.surface_distance, "m",
                 "global start: a point is on the map's surface when a map point shares its voxel of this edge, or a "
                 "neighbouring one; the margin is then taken on that share (0: on the inlier fraction)")
        .range(0.0, 2.0);
    t.add_double("retry_interval", g.retry_interval, "s", "global start: time between attempts while nothing verifies")
        .range(0.0, 60.0);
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
  {
    const LiveSettings d;
    PipelineSection s;
    s.key = "live";
    s.doc = "faults of a live stream: a silent lidar, stamps that jump back";
    s.params
        .add_double("scan_timeout", d.scan_timeout, "s",
                    "IMU time without a scan after which frames say no_scans (again every scan_timeout; 0: never)")
        .range(0.0, 3600.0);
    s.params
        .add_double("backward_tolerance", d.backward_tolerance, "s",
                    "a scan or IMU sample older than its stream's last by more than this resets the session and starts over")
        .range(0.001, 1e6);
    sections.push_back(s);
  }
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
    const auto parsed = parse_assignment(assignment);
    if (!parsed) {
      problems.push_back({SourceLocation{"<command line>", 0, 0, assignment}, "expected --set key.path=value"});
      ok = false;
      continue;
    }
    try {
      config.set(parsed->first, parsed->second);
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
    const Config node = pipeline[section][key];
    if (node.is_sequence() && node.size() != 6 && node.size() != 7) {
      out.push_back({node.location(), "expected 6 ([x y z roll pitch yaw]) or 7 ([x y z qx qy qz qw]) numbers, got " +
                                          std::to_string(node.size())});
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
    return Status::error(
        Status::Code::kInvalidArgument,
        node.location().to_string() + ": expected 6 ([x y z roll pitch yaw]) or 7 ([x y z qx qy qz qw]) numbers");
  }
  T.translation() = Vector3(v[0], v[1], v[2]);
  return T;
}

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
  s.unmodelled_rotation_sigma = est.get<double>("unmodelled_rotation_sigma");
  s.unmodelled_position_sigma = est.get<double>("unmodelled_position_sigma");
  s.max_imu_gap = est.get<double>("max_imu_gap");
  s.init_rotation_sigma = init.get<double>("rotation_sigma");
  s.init_position_sigma = init.get<double>("position_sigma");
  s.init_velocity_sigma = init.get<double>("velocity_sigma");
  s.init_acc_bias_sigma = init.get<double>("acc_bias_sigma");
  s.init_gyro_bias_sigma = init.get<double>("gyro_bias_sigma");
  s.num_threads = threads;
  return s;
}

}  // namespace detail

}  // namespace tether
