// make_session_setup: from a checked pipeline to the modules, map model and settings a session
// is made of.
#include <tether/engine/session.hpp>

#include <tether/engine/estimator/map_footprint.hpp>
#include <tether/engine/map_cache.hpp>
#include <tether/engine/pipeline_settings.hpp>
#include <tether/io.hpp>
#include <tether/log.hpp>
#include <tether/pose_config.hpp>

#include "../pipeline_parts.hpp"

#include <chrono>

namespace tether {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

}  // namespace

Result<SessionSetup> make_session_setup(const Config& pipeline, const ModuleHost& host, const ModuleContext& context,
                                        const SourceInfo& info) {
  auto settings = read_pipeline_settings(pipeline);
  if (!settings) return settings.status();
  return make_session_setup(pipeline, *settings, host, context, info);
}

Result<SessionSetup> make_session_setup(const Config& pipeline, const PipelineSettings& read, const ModuleHost& host,
                                        const ModuleContext& context, const SourceInfo& info) {
  using detail::make_module;
  SessionSetup setup;
  const Config preprocess = pipeline["preprocess"];
  for (std::size_t i = 0; i < preprocess.size(); ++i) {
    auto stage = make_module<Preprocessor>(host, preprocess[i], "module", context);
    if (!stage) return stage.status();
    setup.preprocess.emplace_back(detail::instance_name(preprocess[i], "module"), std::move(*stage));
  }
  if (pipeline.has("registration")) {
    auto backend = make_module<RegistrationBackend>(host, pipeline["registration"], "module", context);
    if (!backend) return backend.status();
    setup.registration = std::move(*backend);
  }
  const Config factor_nodes = pipeline["factors"];
  for (std::size_t i = 0; i < factor_nodes.size(); ++i) {
    auto plugin = make_module<FactorPlugin>(host, factor_nodes[i], "plugin", context);
    if (!plugin) return plugin.status();
    setup.plugins.emplace_back(detail::instance_name(factor_nodes[i], "plugin"), std::move(*plugin));
  }

  PipelineSettings p = read;  // a copy: the estimator's thread count is set below
  // Poses were checked by check_pipeline(); a caller that did not check gets the error here.
  try {
    if (!p.T_imu_lidar.empty()) {
      setup.T_imu_lidar = pose_from_numbers(p.T_imu_lidar, pipeline["extrinsics"]["T_imu_lidar"].location());
    } else if (info.T_imu_lidar) {
      setup.T_imu_lidar = *info.T_imu_lidar;
    }
    if (!p.init.pose.empty()) setup.initial.T_world_imu = pose_from_numbers(p.init.pose, pipeline["init"]["pose"].location());
  } catch (const ConfigError& e) {
    return Status::error(Status::Code::kInvalidArgument, e.what());
  }
  setup.live = p.live;

  if (!setup.registration) {
    spdlog::info("estimator: none (no registration section); scans are read and preprocessed only");
    return setup;
  }

  // The estimator runs when there is a registration backend; the map when the mode uses one.
  EstimatorSettings& settings = p.estimator;
  settings.num_threads = context.num_threads;
  const bool odometry = settings.mode == EstimatorMode::kOdometry;
  std::shared_ptr<const TargetModel> map;
  // Odometry has no map factors, but a start without an initial pose still needs the map to
  // find where it is (the trajectory is then in the map's frame, comparable with the others).
  const bool global_start = p.init.pose.empty() && !p.init.from_reference && pipeline.has("global");
  const std::string map_path = p.map.path.empty() ? info.map_path : p.map.path;
  if (!odometry || global_start) {
    if (map_path.empty()) {
      if (odometry) {
        return Status::error(Status::Code::kInvalidArgument,
                             "the global start (`global:` without init.pose) needs a prior map: set map.path, use a source "
                             "that has one, or give init.pose");
      }
      return Status::error(Status::Code::kInvalidArgument, std::string("estimator mode '") + to_string(settings.mode) +
                                                               "' needs a prior map: set map.path, use a source that has one, "
                                                               "or estimator.mode: odometry");
    }
    MapCacheOptions cache;
    cache.read_cache = cache.write_cache = p.map.cache;
    MapCacheReport report;
    auto target = load_or_build_map_target(*setup.registration, map_path, nullptr, cache, &report);
    if (!target) return target.status();
    spdlog::info("map: {} ({} {}, {:.0f} ms{})", map_path, (*target)->size(), "cells", report.elapsed_ms,
                 report.loaded_from_cache ? ", from the cache" : "");
    if (!report.warning.empty()) spdlog::warn("map cache: {}", report.warning);
    map = *target;
  }
  setup.estimator = settings;
  setup.map_path = map_path;
  setup.map = map;
  setup.estimator_map = odometry ? nullptr : map;
  // Re-localization is on wherever it can work: a map the estimator uses (not odometry mode)
  // and a `global:` localizer. Asked for explicitly without a localizer, it is an error;
  // odometry mode has nothing to re-localize against and runs without it.
  const Config relocalize_node = pipeline["init"]["relocalize"];
  const bool relocalize_asked = relocalize_node.is_defined();
  bool relocalize = p.init.relocalize;
  if (relocalize && !setup.estimator_map) {
    if (relocalize_asked) spdlog::info("re-localization: off in {} mode (no map factors, never lost)", to_string(settings.mode));
    relocalize = false;
  }
  if (relocalize && !pipeline.has("global")) {
    if (relocalize_asked) {
      return Status::error(
          Status::Code::kInvalidArgument,
          relocalize_node.location().to_string() + ": init.relocalize needs a `global:` localizer (bbs2d, bbs4d, ...)");
    }
    spdlog::info("re-localization: off (no `global:` localizer): a lost estimate stays lost");
    relocalize = false;
  }
  // The map's points, when the footprint (lost detection) or a global localizer needs them.
  const bool footprint_wanted = setup.estimator_map && settings.lost_after > 0.0;
  if (footprint_wanted || ((global_start || relocalize) && map)) {
    auto points = read_point_cloud(map_path);
    if (!points) return points.status();
    setup.map_points = std::make_shared<const PointCloud>(std::move(*points));
  }
  if (footprint_wanted) {
    const auto t_footprint = Clock::now();
    setup.footprint = std::make_shared<const MapFootprint>(MapFootprint::build(*setup.map_points, p.footprint_cell));
    spdlog::info("map footprint: {} cells of {:.1f} m ({:.0f} ms); off the map there for {:.1f} s: lost", setup.footprint->size(),
                 setup.footprint->cell(), ms_since(t_footprint), settings.lost_after);
  }
  if ((global_start || relocalize) && map) {
    auto made = make_module<GlobalLocalizer>(host, pipeline["global"], "module", context);
    if (!made) return made.status();
    setup.localizer = std::move(*made);
    setup.localizer_name = pipeline["global"]["module"].scalar();
    const auto t_map = Clock::now();
    if (Status s = setup.localizer->set_map(*setup.map_points, p.map.cache ? map_path + ".global" : ""); !s) {
      return Status::error(s.code(), "global: " + s.message());
    }
    spdlog::info("global localizer: map prepared in {:.0f} ms", ms_since(t_map));
  }
  GlobalInitSettings& g = setup.global;
  g = p.global;
  g.gravity.imu = settings.imu;
  g.gravity.gravity = settings.gravity;
  g.gravity.num_threads = context.num_threads;
  if (relocalize && setup.localizer) {
    setup.relocalize = true;
    setup.relocalize_settings = g;
    if (p.init.relocalize_span > 0.0) setup.relocalize_settings.scan_span = p.init.relocalize_span;
    setup.relocalize_radius = p.init.relocalize_radius;
    spdlog::info("re-localization: when tracking is lost, '{}' searches {}", setup.localizer_name,
                 setup.relocalize_radius > 0.0 ? fmt::format("{:.0f} m around the estimate", setup.relocalize_radius)
                                               : std::string("the whole map"));
  }
  const std::vector<double>& v0 = p.init.velocity;
  setup.initial.v_world = Vector3(v0[0], v0[1], v0[2]);
  if (!p.init.pose.empty()) {
    setup.start = SessionSetup::Start::kPose;
  } else if (p.init.from_reference) {
    setup.start = SessionSetup::Start::kFromReference;
  } else if (global_start && map) {
    const std::vector<double>& hint = p.init.hint;
    if (hint.size() == 3) {
      g.hint.has_position = true;
      g.hint.position = Vector3(hint[0], hint[1], 0.0);
      g.hint.radius = hint[2];
    } else if (!hint.empty()) {
      return Status::error(Status::Code::kInvalidArgument,
                           pipeline["init"]["hint"].location().to_string() + ": expected [x, y, radius]");
    }
    setup.start = SessionSetup::Start::kGlobal;
    spdlog::info("no initial pose: gravity estimation over {:.1f} s, then global localization with '{}'", g.gravity.window,
                 setup.localizer_name);
  } else {
    spdlog::warn(
        "no initial pose: set init.pose, init.from_reference, or a `global:` localizer (and a map); "
        "frames are reported as initializing");
  }
  return setup;
}

}  // namespace tether
