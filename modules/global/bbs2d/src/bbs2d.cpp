// global/bbs2d: 3-DoF (x, y, yaw) global localization on a 2D occupancy grid made from a height
// slice of the map, by branch-and-bound (Hess et al. 2016; the paper's initialization, after
// hdl_global_localization).
//
// The slice is taken relative to the local ground (ground.hpp) in the map and in the scan alike,
// so that it stays the same band of walls, trunks and cars where the ground is not flat; with
// `slice.reference: world` the map is cut at fixed world heights and the scan at the same heights
// given the IMU's world height `slice.sensor_z` (flat floors, known mounting height).
#include "ground.hpp"
#include "localizer_common.hpp"
#include "pyramid_cache.hpp"

#include <tether/global_localizer.hpp>

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstring>
#include <sstream>

namespace tether::global {
namespace {

/// Parameters of global/bbs2d.
struct Bbs2dSettings {
  double resolution = 0.25;       ///< [m] cell of the occupancy grid
  double sigma = 0.25;            ///< [m] standard deviation of the score kernel around occupied cells
  int depth = 8;                  ///< pyramid levels above the grid (root blocks of 2^depth cells)
  int sliding_levels = 0;         ///< of those, the lowest this many at full resolution (tight, one read per point)
  bool slice_from_ground = true;  ///< slice.reference: ground (true) or world
  double slice_min = 0.3;         ///< [m] lower end of the map's slice
  double slice_max = 2.8;         ///< [m] upper end of the map's slice
  double scan_margin = 0.4;       ///< [m] the scan's slice is the map's, this much narrower at both ends
  double sensor_z = 0.0;          ///< [m] world mode: world z of the IMU, which places the scan's band
  double ground_cell = 1.0;       ///< [m] cell of the ground estimate
  int ground_window = 4;          ///< cells searched around each ground cell for the lowest point
  int max_points = 1000;          ///< scan cells used by the search (taken at a regular stride)
  int min_points = 30;            ///< fewer slice cells in the scan: no hypotheses
  SearchParams search{0.0, 0.75, 0.1, 2.0, 20.0};  ///< yaw step, score pruning, suppression
};

class Bbs2d final : public GlobalLocalizer {
 public:
  static ParamTable parameters() {
    const Bbs2dSettings d;
    ParamTable t;
    t.add_double("resolution", d.resolution, "m", "cell of the 2D occupancy grid").range(0.02, 5.0);
    t.add_double("sigma", d.sigma, "m", "standard deviation of the score kernel around occupied cells").range(0.01, 5.0);
    t.add_int("depth", d.depth, "", "pyramid levels above the grid: root blocks of 2^depth cells").range(1, 12);
    t.add_int("sliding_levels", d.sliding_levels, "",
              "the lowest pyramid levels kept at full resolution (bounds as wide as a node, one read per scan "
              "cell); the levels above are block levels (twice as wide, one read per block)")
        .range(0, 12);
    t.add_enum("slice.reference", "ground", {"ground", "world"},
               "heights of the slice: above the local ground (map and scan), or world z (scan placed by slice.sensor_z)");
    t.add_double("slice.min_height", d.slice_min, "m", "lower end of the height slice").range(-1000.0, 1000.0);
    t.add_double("slice.max_height", d.slice_max, "m", "upper end of the height slice").range(-1000.0, 1000.0);
    t.add_double("slice.scan_margin", d.scan_margin, "m",
                 "the scan's slice is the map's narrowed by this at both ends (absorbs ground estimation errors)")
        .range(0.0, 10.0);
    t.add_double("slice.sensor_z", d.sensor_z, "m", "reference world: world z of the IMU while the scan was taken")
        .range(-1000.0, 1000.0);
    t.add_double("ground.cell", d.ground_cell, "m", "cell of the local ground estimate").range(0.1, 20.0);
    t.add_int("ground.window", d.ground_window, "", "cells on each side searched for the lowest point").range(0, 50);
    t.add_int("max_points", d.max_points, "", "scan slice cells used by the search (regular stride)").range(10, 100000);
    t.add_int("min_points", d.min_points, "", "fewer scan slice cells than this: no hypotheses").range(1, 100000);
    d.search.declare(t, "cell", "x, y");
    return t;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    try {
      Bbs2dSettings s;
      s.resolution = params.get<double>("resolution");
      s.sigma = params.get<double>("sigma");
      s.depth = params.get<int>("depth");
      s.sliding_levels = params.get<int>("sliding_levels");
      if (s.sliding_levels > s.depth) return invalid(params["sliding_levels"], "must not exceed depth");
      const std::string reference = params["slice"]["reference"].as<std::string>();
      if (reference != "ground" && reference != "world") {
        return invalid(params["slice"]["reference"], "must be ground or world, got '" + reference + "'");
      }
      s.slice_from_ground = reference == "ground";
      s.slice_min = params["slice"]["min_height"].as<double>();
      s.slice_max = params["slice"]["max_height"].as<double>();
      s.sensor_z = params["slice"]["sensor_z"].as<double>();
      s.scan_margin = params["slice"]["scan_margin"].as<double>();
      s.ground_cell = params["ground"]["cell"].as<double>();
      s.ground_window = params["ground"]["window"].as<int>();
      s.max_points = params.get<int>("max_points");
      s.min_points = params.get<int>("min_points");
      s.search = SearchParams::read(params);
      if (!(s.slice_max > s.slice_min)) {
        return invalid(params["slice"]["max_height"], "must be above slice.min_height");
      }
      if (!(s.slice_max - s.scan_margin > s.slice_min + s.scan_margin)) {
        return invalid(params["slice"]["scan_margin"], "leaves no scan slice: must be below half the slice's height");
      }
      if (!(s.resolution > 0.0) || !(s.sigma > 0.0)) return invalid(params["resolution"], "must be positive");
      settings_ = s;
      num_threads_ = std::max(1, context.num_threads);
      return Status::ok();
    } catch (const std::exception& e) {
      return Status::error(Status::Code::kInvalidArgument, e.what());
    }
  }

  Status set_map(const PointCloud& map, const std::string& cache_path) override {
    const auto start = std::chrono::steady_clock::now();
    ready_ = false;
    if (map.empty()) return Status::error(Status::Code::kInsufficientData, "bbs2d: the map has no points");
    const std::string key = cache_key(map);
    std::string file;
    if (!cache_path.empty()) {
      file = cache_file_name(cache_path, "bbs2d", key);
      std::string extra;
      const Status loaded = load_pyramid<2>(file, key, pyramid_, &extra);
      if (loaded && decode_extra(extra)) {
        ready_ = true;
        last_cache_loaded_ = true;
        last_set_map_ms_ = elapsed_ms(start);
        spdlog::info("bbs2d: map grids loaded from {} in {:.1f} ms", file, last_set_map_ms_);
        return Status::ok();
      }
      if (loaded.code() != Status::Code::kNotFound) {
        spdlog::warn("bbs2d: cache {} not used ({}); rebuilding", file, loaded ? "bad ground field" : loaded.message());
      }
    }
    last_cache_loaded_ = false;
    Status built = build(map);
    if (!built) return built;
    if (!file.empty()) {
      const Status saved = save_pyramid<2>(file, key, pyramid_, encode_extra());
      if (!saved) spdlog::warn("bbs2d: map cache not written: {}", saved.message());
    }
    ready_ = true;
    last_set_map_ms_ = elapsed_ms(start);
    spdlog::info("bbs2d: {} x {} grid at {} m, {} levels, built in {:.1f} ms", pyramid_.levels[0].size[0],
                 pyramid_.levels[0].size[1], settings_.resolution, pyramid_.depth(), last_set_map_ms_);
    return Status::ok();
  }

  Status localize(const PointCloud& scan, const GlobalSearchHint& hint, std::size_t max_hypotheses,
                  std::vector<PoseHypothesis>& ranked) override {
    ranked.clear();
    if (!ready_) return Status::error(Status::Code::kInvalidArgument, "bbs2d: localize() before a successful set_map()");
    if (scan.empty()) return Status::error(Status::Code::kInsufficientData, "bbs2d: the scan has no points");
    if (max_hypotheses == 0) return Status::ok();
    const Bbs2dSettings& s = settings_;

    double sensor_height = 0.0;  // IMU above the scan's ground (ground mode) or its world z (world mode)
    const double lo = s.slice_min + s.scan_margin, hi = s.slice_max - s.scan_margin;
    std::vector<Eigen::Vector3d> slice;
    if (s.slice_from_ground) {
      GroundField::Settings gs;
      gs.cell = s.ground_cell;
      gs.window = s.ground_window;
      gs.plane_fallback = true;
      const GroundField ground = GroundField::estimate(scan.points, gs);
      for (const Eigen::Vector3f& p : scan.points) {
        const float h = p.z() - ground.height(p.x(), p.y());
        if (p.allFinite() && h >= lo && h <= hi) slice.push_back(p.cast<double>());
      }
      float under = 0.0f;
      if (!ground.plane_height(0.0f, 0.0f, under)) under = ground.height(0.0f, 0.0f);
      sensor_height = std::isfinite(under) ? -static_cast<double>(under) : 0.0;
    } else {
      for (const Eigen::Vector3f& p : scan.points) {
        const double z = p.z() + s.sensor_z;
        if (p.allFinite() && z >= lo && z <= hi) slice.push_back(p.cast<double>());
      }
      sensor_height = s.sensor_z;
    }
    const std::vector<Eigen::Vector3d> points = downsample<2>(slice, s.resolution, static_cast<std::size_t>(s.max_points));
    if (points.size() < static_cast<std::size_t>(s.min_points)) {
      spdlog::debug("bbs2d: {} scan cells in the slice (< {}): no hypotheses", points.size(), s.min_points);
      return Status::ok();
    }

    DriverSettings d;
    d.resolution = s.resolution;
    d.sigma = s.sigma;
    s.search.apply_to(d);
    d.num_threads = num_threads_;
    const bnb::Grid<2>& base = pyramid_.levels.front();
    const Index<2> first{base.min[0], base.min[1]};
    const Index<2> last{base.min[0] + base.size[0] - 1, base.min[1] + base.size[1] - 1};
    bnb::SearchStats stats;
    ranked = search<2>(pyramid_, points, first, last, hint, max_hypotheses, d, &stats);
    spdlog::debug("bbs2d: {} scan cells, {} roots, {} nodes, {} leaves, {} grid reads, {} hypotheses", points.size(),
                  stats.roots, stats.nodes, stats.leaves, stats.reads, ranked.size());
    for (PoseHypothesis& h : ranked) {
      const Vector3 t = h.T_world_imu.translation();
      if (s.slice_from_ground) {
        const float g = ground_.height(static_cast<float>(t.x()), static_cast<float>(t.y()));
        h.T_world_imu.translation().z() = (std::isfinite(g) ? g : 0.0) + sensor_height;
      } else {
        h.T_world_imu.translation().z() = sensor_height;
      }
    }
    return Status::ok();
  }

 private:
  static Status invalid(const Config& node, const std::string& why) {
    return Status::error(Status::Code::kInvalidArgument, node.location().to_string() + ": " + why);
  }
  static double elapsed_ms(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }

  /// Everything that shapes the grids; search-only parameters are not part of it.
  std::string cache_key(const PointCloud& map) const {
    const Bbs2dSettings& s = settings_;
    std::ostringstream k;
    k.precision(17);
    k << "bbs2d/3 resolution=" << s.resolution << " sigma=" << s.sigma << " depth=" << s.depth
      << " sliding=" << s.sliding_levels
      << " reference=" << (s.slice_from_ground ? "ground" : "world") << " slice=" << s.slice_min << "," << s.slice_max
      << " ground=" << s.ground_cell << "," << s.ground_window << " points=" << map.size() << " hash=" << hex16(hash_points(map));
    return k.str();
  }

  Status build(const PointCloud& map) {
    const Bbs2dSettings& s = settings_;
    GroundField::Settings gs;
    gs.cell = s.ground_cell;
    gs.window = s.ground_window;
    ground_ = GroundField::estimate(map.points, gs);
    const double inv = 1.0 / s.resolution;
    std::vector<Index<2>> occupied;
    for (const Eigen::Vector3f& p : map.points) {
      if (!p.allFinite()) continue;
      const double h = s.slice_from_ground ? p.z() - ground_.height(p.x(), p.y()) : p.z();
      if (h >= s.slice_min && h <= s.slice_max) occupied.push_back(cell_of<2>(p.cast<double>(), inv));
    }
    if (occupied.empty()) {
      std::ostringstream why;
      why << "bbs2d: no map point lies in the slice [" << s.slice_min << ", " << s.slice_max << "] m "
          << (s.slice_from_ground ? "above the ground" : "of world z") << " (" << map.size() << " map points)";
      return Status::error(Status::Code::kInsufficientData, why.str());
    }
    std::sort(occupied.begin(), occupied.end());
    occupied.erase(std::unique(occupied.begin(), occupied.end()), occupied.end());
    pyramid_ = bnb::Pyramid<2>::build(make_score_grid<2>(occupied, s.resolution, s.sigma), s.depth, s.sliding_levels);
    return Status::ok();
  }

  std::string encode_extra() const { return ground_.serialize(); }
  bool decode_extra(const std::string& extra) { return ground_.deserialize(extra); }

  Bbs2dSettings settings_;
  bnb::Pyramid<2> pyramid_;
  GroundField ground_;
  int num_threads_ = 1;  ///< the host's thread count, for the search
  bool ready_ = false;
  bool last_cache_loaded_ = false;
  double last_set_map_ms_ = 0.0;
};

}  // namespace
}  // namespace tether::global

TETHER_MODULE(tether::GlobalLocalizer, tether::global::Bbs2d, "bbs2d", "0.1.0",
              "2D branch-and-bound (x, y, yaw) on an occupancy grid of a height slice of the map")
