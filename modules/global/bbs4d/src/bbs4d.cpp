// global/bbs4d: 4-DoF (x, y, z, yaw) global localization by branch-and-bound over a 3D occupancy of
// the map, for places where a 2D slice is ambiguous or the ground is not flat (the paper's future
// work, Aoki et al. 2024, does 4-DoF the same way on a GPU).
//
// The map's voxels, smoothed by a Gaussian kernel, are the score grid; the bounds come from a max
// pyramid built like OctoMap's inner nodes (branch_and_bound.hpp). The whole gravity-aligned scan
// is matched, floor and ceiling included: they fix z, walls and furniture fix x, y and yaw.
#include "pyramid_localizer.hpp"

#include <tether/global_localizer.hpp>

#include <spdlog/spdlog.h>

#include <chrono>
#include <sstream>

namespace tether::global {
namespace {

/// Parameters of global/bbs4d.
struct Bbs4dSettings {
  /// Voxels of 0.2 m, root blocks of 2^5 voxels, 2000 scan voxels, 30 structure voxels at least.
  GridSettings grid{0.2, 0.2, 5, 2000, 30, 1.0, 4, SearchParams{0.0, 0.75, 0.1, 1.0, 20.0}};
  double structure_height = 0.3;     ///< [m] voxels this far above the scan's ground count as structure
  double max_floor_fraction = 0.25;  ///< floor voxels are thinned to at most this fraction of those searched
  std::vector<double> z_window;      ///< [m] world z range of the IMU searched; empty = the map's height range
};

class Bbs4d final : public GlobalLocalizer {
 public:
  static const SettingsTable<Bbs4dSettings>& settings_table() {
    using S = Bbs4dSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      GridSettings::declare(t, &S::grid,
                            GridWords{"voxel edge of the 3D occupancy", "voxel", "x, y, z",
                                      "fewer structure voxels (above the scan's ground) than this: no hypotheses", 10});
      t.add("structure_height", "m", "scan voxels this far above the scan's ground are structure", &S::structure_height)
          .range(0.0, 10.0);
      t.add("max_floor_fraction", "", "floor voxels (below structure_height) are thinned to at most this fraction of the scan",
            &S::max_floor_fraction)
          .range(0.0, 0.95);
      t.add("z_window", "m", "world z range [min, max] of the IMU to search; [] = the map's height range", &S::z_window);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    Bbs4dSettings s;
    if (Status read = settings_table().read(params, s); !read) return read;
    if (!s.z_window.empty() && (s.z_window.size() != 2 || !(s.z_window[1] >= s.z_window[0]))) {
      return invalid_param(params["z_window"], "expected [] or [min, max] with min <= max");
    }
    settings_ = s;
    num_threads_ = std::max(1, context.num_threads);
    return Status::ok();
  }

  Status set_map(const PointCloud& map, const std::string& cache_path) override {
    const auto start = std::chrono::steady_clock::now();
    ready_ = false;
    std::size_t finite = 0;
    for (const Eigen::Vector3f& p : map.points) finite += p.allFinite() ? 1 : 0;
    if (finite == 0) return Status::error(Status::Code::kInsufficientData, "bbs4d: the map has no (finite) points");
    std::size_t occupied = 0;
    const auto build = [&]() {
      const double inv = 1.0 / settings_.grid.resolution;
      std::vector<Index<3>> cells;
      cells.reserve(map.size());
      for (const Eigen::Vector3f& p : map.points) {
        if (p.allFinite()) cells.push_back(cell_of<3>(p.cast<double>(), inv));
      }
      std::sort(cells.begin(), cells.end());
      cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
      occupied = cells.size();
      pyramid_ = bnb::Pyramid<3>::build(make_score_grid<3>(cells, settings_.grid.resolution, settings_.grid.sigma),
                                        settings_.grid.depth);
      return Status::ok();
    };
    auto loaded = load_or_build_pyramid<3>(
        "bbs4d", cache_path, cache_key(map), pyramid_, build, [] { return std::string(); },
        [](const std::string& extra) { return extra.empty(); });
    if (!loaded) return loaded.status();
    ready_ = true;
    if (*loaded) return Status::ok();
    const bnb::Grid<3>& g = pyramid_.levels.front();
    spdlog::info("bbs4d: {} occupied voxels in {} x {} x {} at {} m, {} levels, built in {:.1f} ms", occupied, g.size[0],
                 g.size[1], g.size[2], settings_.grid.resolution, pyramid_.depth(), elapsed_ms(start));
    return Status::ok();
  }

  Status localize(const PointCloud& scan, const GlobalSearchHint& hint, std::size_t max_hypotheses,
                  std::vector<PoseHypothesis>& ranked) override {
    ranked.clear();
    if (Status checked = check_localize("bbs4d", ready_, scan); !checked) return checked;
    if (max_hypotheses == 0) return Status::ok();
    const Bbs4dSettings& s = settings_;

    std::vector<Eigen::Vector3d> finite;
    finite.reserve(scan.size());
    for (const Eigen::Vector3f& p : scan.points) {
      if (p.allFinite()) finite.push_back(p.cast<double>());
    }
    const std::vector<Eigen::Vector3d> points =
        downsample<3>(finite, s.grid.resolution, static_cast<std::size_t>(s.grid.max_points));
    // A scan of the floor alone matches the floor anywhere: require structure above it.
    std::vector<Eigen::Vector3f> as_float;
    as_float.reserve(points.size());
    for (const Eigen::Vector3d& p : points) as_float.push_back(p.cast<float>());
    const GroundField ground = GroundField::estimate(as_float, s.grid.ground(true));
    std::vector<Eigen::Vector3d> structure, floor;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3f& p = as_float[i];
      (p.z() - ground.height(p.x(), p.y()) > s.structure_height ? structure : floor).push_back(points[i]);
    }
    if (structure.size() < static_cast<std::size_t>(s.grid.min_points)) {
      spdlog::debug("bbs4d: {} structure voxels in the scan (< {}): no hypotheses", structure.size(), s.grid.min_points);
      return Status::ok();
    }
    // The floor fits everywhere: keep enough of it to fix z, not so much that it drowns the walls.
    const std::size_t max_floor = static_cast<std::size_t>(s.max_floor_fraction / std::max(1e-6, 1.0 - s.max_floor_fraction) *
                                                           static_cast<double>(structure.size()));
    std::vector<Eigen::Vector3d> used = structure;
    const std::size_t keep = std::min(floor.size(), max_floor);
    for (std::size_t i = 0; i < keep; ++i) used.push_back(floor[i * floor.size() / keep]);

    const DriverSettings d = s.grid.driver(num_threads_);
    const bnb::Grid<3>& base = pyramid_.levels.front();
    Index<3> lo{base.min[0], base.min[1], base.min[2]};
    Index<3> hi{base.min[0] + base.size[0] - 1, base.min[1] + base.size[1] - 1, base.min[2] + base.size[2] - 1};
    if (!s.z_window.empty()) {
      lo[2] = static_cast<int>(std::floor(s.z_window[0] / s.grid.resolution));
      hi[2] = static_cast<int>(std::ceil(s.z_window[1] / s.grid.resolution));
    }
    bnb::SearchStats stats;
    ranked = search<3>(pyramid_, used, lo, hi, hint, max_hypotheses, d, &stats);
    spdlog::debug("bbs4d: {} scan voxels ({} floor), {} roots, {} nodes, {} leaves, {} grid reads, {} hypotheses", used.size(),
                  keep, stats.roots, stats.nodes, stats.leaves, stats.reads, ranked.size());
    return Status::ok();
  }

 private:
  std::string cache_key(const PointCloud& map) const {
    std::ostringstream k;
    k.precision(17);
    k << "bbs4d/1 resolution=" << settings_.grid.resolution << " sigma=" << settings_.grid.sigma
      << " depth=" << settings_.grid.depth << " points=" << map.size() << " hash=" << hex16(hash_points(map));
    return k.str();
  }

  Bbs4dSettings settings_;
  bnb::Pyramid<3> pyramid_;
  int num_threads_ = 1;  ///< the host's thread count, for the search
  bool ready_ = false;
};

}  // namespace
}  // namespace tether::global

TETHER_MODULE(tether::GlobalLocalizer, tether::global::Bbs4d, "bbs4d", "0.1.0",
              "4-DoF branch-and-bound (x, y, z, yaw) over a 3D occupancy pyramid of the map")
