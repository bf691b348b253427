// global/bbs2d: 3-DoF (x, y, yaw) global localization on a 2D occupancy grid made from a height
// slice of the map, by branch-and-bound (Hess et al. 2016; the paper's initialization, after
// hdl_global_localization).
//
// The slice is taken relative to the local ground (ground.hpp) in the map and in the scan alike,
// so that it stays the same band of walls, trunks and cars where the ground is not flat; with
// `slice.reference: world` the map is cut at fixed world heights and the scan at the same heights
// given the IMU's world height `slice.sensor_z` (flat floors, known mounting height).
#include "pyramid_localizer.hpp"

#include <tether/global_localizer.hpp>

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstring>
#include <sstream>

namespace tether::global {
namespace {

/// Parameters of global/bbs2d.
struct Bbs2dSettings {
  /// Cells of 0.25 m, root blocks of 2^8 cells, 1000 scan cells, 30 slice cells at least.
  GridSettings grid{0.25, 0.25, 8, 1000, 30, 1.0, 4, SearchParams{0.0, 0.75, 0.1, 2.0, 20.0}};
  int sliding_levels = 0;         ///< of those, the lowest this many at full resolution (tight, one read per point)
  bool slice_from_ground = true;  ///< slice.reference: ground (true) or world
  double slice_min = 0.3;         ///< [m] lower end of the map's slice
  double slice_max = 2.8;         ///< [m] upper end of the map's slice
  double scan_margin = 0.4;       ///< [m] the scan's slice is the map's, this much narrower at both ends
  double sensor_z = 0.0;          ///< [m] world mode: world z of the IMU, which places the scan's band
};

class Bbs2d final : public GlobalLocalizer {
 public:
  static const SettingsTable<Bbs2dSettings>& settings_table() {
    using S = Bbs2dSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      GridSettings::declare(
          t, &S::grid,
          GridWords{"cell of the 2D occupancy grid", "cell", "x, y", "fewer scan slice cells than this: no hypotheses", 12});
      t.add("sliding_levels", "",
            "the lowest pyramid levels kept at full resolution (bounds as wide as a node, one read per scan "
            "cell); the levels above are block levels (twice as wide, one read per block)",
            &S::sliding_levels)
          .range(0, 12);
      t.add_enum("slice.reference", std::vector<std::pair<std::string, bool>>{{"ground", true}, {"world", false}},
                 "heights of the slice: above the local ground (map and scan), or world z (scan placed by slice.sensor_z)",
                 &S::slice_from_ground);
      t.add("slice.min_height", "m", "lower end of the height slice", &S::slice_min).range(-1000.0, 1000.0);
      t.add("slice.max_height", "m", "upper end of the height slice", &S::slice_max).range(-1000.0, 1000.0);
      t.add("slice.scan_margin", "m",
            "the scan's slice is the map's narrowed by this at both ends (absorbs ground estimation errors)", &S::scan_margin)
          .range(0.0, 10.0);
      t.add("slice.sensor_z", "m", "reference world: world z of the IMU while the scan was taken", &S::sensor_z)
          .range(-1000.0, 1000.0);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    Bbs2dSettings s;
    if (Status read = settings_table().read(params, s); !read) return read;
    if (s.sliding_levels > s.grid.depth) return invalid_param(params["sliding_levels"], "must not exceed depth");
    if (!(s.slice_max > s.slice_min)) {
      return invalid_param(params["slice"]["max_height"], "must be above slice.min_height");
    }
    if (!(s.slice_max - s.scan_margin > s.slice_min + s.scan_margin)) {
      return invalid_param(params["slice"]["scan_margin"], "leaves no scan slice: must be below half the slice's height");
    }
    settings_ = s;
    num_threads_ = std::max(1, context.num_threads);
    return Status::ok();
  }

  Status set_map(const PointCloud& map, const std::string& cache_path) override {
    const auto start = std::chrono::steady_clock::now();
    ready_ = false;
    if (map.empty()) return Status::error(Status::Code::kInsufficientData, "bbs2d: the map has no points");
    auto loaded = load_or_build_pyramid<2>(
        "bbs2d", cache_path, cache_key(map), pyramid_, [&] { return build(map); }, [&] { return encode_extra(); },
        [&](const std::string& extra) { return decode_extra(extra); });
    if (!loaded) return loaded.status();
    last_cache_loaded_ = *loaded;
    if (*loaded) {
      ready_ = true;
      last_set_map_ms_ = elapsed_ms(start);
      return Status::ok();
    }
    ready_ = true;
    last_set_map_ms_ = elapsed_ms(start);
    spdlog::info("bbs2d: {} x {} grid at {} m, {} levels, built in {:.1f} ms", pyramid_.levels[0].size[0],
                 pyramid_.levels[0].size[1], settings_.grid.resolution, pyramid_.depth(), last_set_map_ms_);
    return Status::ok();
  }

  Status localize(const PointCloud& scan, const GlobalSearchHint& hint, std::size_t max_hypotheses,
                  std::vector<PoseHypothesis>& ranked) override {
    ranked.clear();
    if (Status checked = check_localize("bbs2d", ready_, scan); !checked) return checked;
    if (max_hypotheses == 0) return Status::ok();
    const Bbs2dSettings& s = settings_;

    double sensor_height = 0.0;  // IMU above the scan's ground (ground mode) or its world z (world mode)
    const double lo = s.slice_min + s.scan_margin, hi = s.slice_max - s.scan_margin;
    std::vector<Eigen::Vector3d> slice;
    if (s.slice_from_ground) {
      const GroundField ground = GroundField::estimate(scan.points, s.grid.ground(true));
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
    const std::vector<Eigen::Vector3d> points =
        downsample<2>(slice, s.grid.resolution, static_cast<std::size_t>(s.grid.max_points));
    if (points.size() < static_cast<std::size_t>(s.grid.min_points)) {
      spdlog::debug("bbs2d: {} scan cells in the slice (< {}): no hypotheses", points.size(), s.grid.min_points);
      return Status::ok();
    }

    const DriverSettings d = s.grid.driver(num_threads_);
    const bnb::Grid<2>& base = pyramid_.levels.front();
    const Index<2> first{base.min[0], base.min[1]};
    const Index<2> last{base.min[0] + base.size[0] - 1, base.min[1] + base.size[1] - 1};
    bnb::SearchStats stats;
    ranked = search<2>(pyramid_, points, first, last, hint, max_hypotheses, d, &stats);
    spdlog::debug("bbs2d: {} scan cells, {} roots, {} nodes, {} leaves, {} grid reads, {} hypotheses", points.size(), stats.roots,
                  stats.nodes, stats.leaves, stats.reads, ranked.size());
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
  /// Everything that shapes the grids; search-only parameters are not part of it.
  std::string cache_key(const PointCloud& map) const {
    const Bbs2dSettings& s = settings_;
    std::ostringstream k;
    k.precision(17);
    k << "bbs2d/3 resolution=" << s.grid.resolution << " sigma=" << s.grid.sigma << " depth=" << s.grid.depth
      << " sliding=" << s.sliding_levels << " reference=" << (s.slice_from_ground ? "ground" : "world")
      << " slice=" << s.slice_min << "," << s.slice_max << " ground=" << s.grid.ground_cell << "," << s.grid.ground_window
      << " points=" << map.size() << " hash=" << hex16(hash_points(map));
    return k.str();
  }

  Status build(const PointCloud& map) {
    const Bbs2dSettings& s = settings_;
    ground_ = GroundField::estimate(map.points, s.grid.ground(false));
    const double inv = 1.0 / s.grid.resolution;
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
    pyramid_ =
        bnb::Pyramid<2>::build(make_score_grid<2>(occupied, s.grid.resolution, s.grid.sigma), s.grid.depth, s.sliding_levels);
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
