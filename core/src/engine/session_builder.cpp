// make_session_setup: from a checked pipeline to the modules, map model and settings a session
// is made of.
#include <tether/engine/session.hpp>

#include <tether/engine/estimator/map_footprint.hpp>
#include <tether/io.hpp>
#include <tether/log.hpp>
#include <tether/engine/map_cache.hpp>

#include "../pipeline_parts.hpp"

#include <chrono>

namespace tether {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

}  // namespace

Result<SessionSetup> make_session_setup(const Config& pipeline, const ModuleHost& host, const ModuleContext& context,
                                        const SourceInfo& info) {
  using detail::find_section;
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

  if (pipeline["extrinsics"].has("T_imu_lidar")) {
    auto T = detail::parse_extrinsic(pipeline["extrinsics"]["T_imu_lidar"]);
    if (!T) return T.status();
    setup.T_imu_lidar = *T;
  } else if (info.T_imu_lidar) {
    setup.T_imu_lidar = *info.T_imu_lidar;
  }

  const Config live_node = with_defaults(pipeline["live"], find_section("live")->params);
  setup.live.scan_timeout = live_node.get<double>("scan_timeout");
  setup.live.backward_tolerance = live_node.get<double>("backward_tolerance");

  if (!setup.registration) {
    spdlog::info("estimator: none (no registration section); scans are read and preprocessed only");
    return setup;
  }

  // The estimator runs when there is a registration backend; the map when the mode uses one.
  const Config est_node = with_defaults(pipeline["estimator"], find_section("estimator")->params);
  const Config init_node = with_defaults(pipeline["init"], find_section("init")->params);
  const Config map_node = with_defaults(pipeline["map"], find_section("map")->params);
  const EstimatorSettings settings = detail::estimator_settings(est_node, init_node, context.num_threads);
  std::shared_ptr<const TargetModel> map;
  // Odometry has no map factors, but a start without an initial pose still needs the map to
  // find where it is (the trajectory is then in the map's frame, comparable with the others).
  const bool global_start = !init_node.has("pose") && !init_node.get<bool>("from_reference") && pipeline.has("global");
  const std::string map_path = map_node.has("path") ? map_node.resolve_path(map_node.get<std::string>("path")) : info.map_path;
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
  setup.estimator_map = settings.mode == "odometry" ? nullptr : map;
  // Re-localization is on wherever it can work: a map the estimator uses (not odometry mode)
  // and a `global:` localizer. Asked for explicitly without a localizer, it is an error;
  // odometry mode has nothing to re-localize against and runs without it.
  // (init_node carries the defaults, and yaml-cpp nodes share their data: a default is told by its location.)
  const bool relocalize_asked = init_node["relocalize"].location().file != "<default>";
  bool relocalize = init_node.get<bool>("relocalize");
  if (relocalize && !setup.estimator_map) {
    if (relocalize_asked) spdlog::info("re-localization: off in {} mode (no map factors, never lost)", settings.mode);
    relocalize = false;
  }
  if (relocalize && !pipeline.has("global")) {
    if (relocalize_asked) {
      return Status::error(
          Status::Code::kInvalidArgument,
          init_node["relocalize"].location().to_string() + ": init.relocalize needs a `global:` localizer (bbs2d, bbs4d, ...)");
    }
    spdlog::info("re-localization: off (no `global:` localizer): a lost estimate stays lost");
    relocalize = false;
  }
  // The map's points, when the footprint (lost detection) or a global localizer needs them.
  const bool footprint_wanted = setup.estimator_map && settings.lost_after > 0.0;
  if (footprint_wanted || ((global_start || relocalize) && map)) {
    auto read = read_point_cloud(map_path);
    if (!read) return read.status();
    setup.map_points = std::make_shared<const PointCloud>(std::move(*read));
  }
  if (footprint_wanted) {
    const auto t_footprint = Clock::now();
    setup.footprint =
        std::make_shared<const MapFootprint>(MapFootprint::build(*setup.map_points, est_node.get<double>("footprint_cell")));
    spdlog::info("map footprint: {} cells of {:.1f} m ({:.0f} ms); off the map there for {:.1f} s: lost", setup.footprint->size(),
                 setup.footprint->cell(), ms_since(t_footprint), settings.lost_after);
  }
  if ((global_start || relocalize) && map) {
    auto made = make_module<GlobalLocalizer>(host, pipeline["global"], "module", context);
    if (!made) return made.status();
    setup.localizer = std::move(*made);
    setup.localizer_name = pipeline["global"]["module"].scalar();
    const auto t_map = Clock::now();
    if (Status s = setup.localizer->set_map(*setup.map_points, map_node.get<bool>("cache") ? map_path + ".global" : ""); !s) {
      return Status::error(s.code(), "global: " + s.message());
    }
    spdlog::info("global localizer: map prepared in {:.0f} ms", ms_since(t_map));
  }
  GlobalInitSettings& g = setup.global;
  g.gravity.imu = settings.imu;
  g.gravity.gravity = settings.gravity;
  g.gravity.num_threads = context.num_threads;
  g.gravity.window = init_node.get<double>("gravity_window");
  g.scan_span = init_node.get<double>("scan_span");
  g.max_scan_points = static_cast<std::size_t>(init_node.get<int>("max_scan_points"));
  g.max_hypotheses = static_cast<std::size_t>(init_node.get<int>("max_hypotheses"));
  g.min_inlier_fraction = init_node.get<double>("min_inlier_fraction");
  g.min_margin = init_node.get<double>("min_margin");
  g.min_pinned_ratio = init_node.get<double>("min_pinned_ratio");
  g.pinned_span = init_node.get<double>("pinned_span");
  g.surface_distance = init_node.get<double>("surface_distance");
  g.retry_interval = init_node.get<double>("retry_interval");
  g.map_gravity_sigma = init_node.get<double>("map_gravity_sigma");
  if (relocalize && setup.localizer) {
    setup.relocalize = true;
    setup.relocalize_settings = g;
    if (init_node.get<double>("relocalize_span") > 0.0)
      setup.relocalize_settings.scan_span = init_node.get<double>("relocalize_span");
    setup.relocalize_radius = init_node.get<double>("relocalize_radius");
    spdlog::info("re-localization: when tracking is lost, '{}' searches {}", setup.localizer_name,
                 setup.relocalize_radius > 0.0 ? fmt::format("{:.0f} m around the estimate", setup.relocalize_radius)
                                               : std::string("the whole map"));
  }
  const std::vector<double> v0 = init_node.get<std::vector<double>>("velocity");
  setup.initial.v_world = Vector3(v0[0], v0[1], v0[2]);
  if (init_node.has("pose")) {
    auto T = detail::parse_extrinsic(init_node["pose"]);
    if (!T) return T.status();
    setup.initial.T_world_imu = *T;
    setup.start = SessionSetup::Start::kPose;
  } else if (init_node.get<bool>("from_reference")) {
    setup.start = SessionSetup::Start::kFromReference;
  } else if (global_start && map) {
    const std::vector<double> hint = init_node.has("hint") ? init_node.get<std::vector<double>>("hint") : std::vector<double>{};
    if (hint.size() == 3) {
      g.hint.has_position = true;
      g.hint.position = Vector3(hint[0], hint[1], 0.0);
      g.hint.radius = hint[2];
    } else if (!hint.empty()) {
      return Status::error(Status::Code::kInvalidArgument,
                           init_node["hint"].location().to_string() + ": expected [x, y, radius]");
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
