// What bbs2d and bbs4d are both configured with (the score grid, its pyramid, the scan's ground
// estimate, the scan points searched, the search) and how both prepare a map: the pyramid from
// its cache file when that is there and whole, else built and written back.
#pragma once

#include "ground.hpp"
#include "localizer_common.hpp"
#include "pyramid_cache.hpp"

#include <tether/config.hpp>
#include <tether/params.hpp>
#include <tether/settings_table.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <spdlog/spdlog.h>

#include <chrono>
#include <string>

namespace tether::global {

/// How a localizer's parameters are worded in its docs.
struct GridWords {
  std::string resolution;  ///< what `resolution` is, e.g. "cell of the 2D occupancy grid"
  std::string cell;        ///< the grid's element: "cell", "voxel"
  std::string axes;        ///< the suppression's axes: "x, y"
  std::string min_points;  ///< what `min_points` counts
  int max_depth = 10;
};

struct GridSettings {
  double resolution = 0.25;  ///< [m] cell of the score grid
  double sigma = 0.25;       ///< [m] standard deviation of the score kernel around occupied cells
  int depth = 8;             ///< pyramid levels above the grid (root blocks of 2^depth cells)
  int max_points = 1000;     ///< scan cells used by the search (taken at a regular stride)
  int min_points = 30;       ///< fewer usable scan cells: no hypotheses
  double ground_cell = 1.0;  ///< [m] cell of the ground estimate
  int ground_window = 4;     ///< cells searched around each ground cell for the lowest point
  SearchParams search;

  /// Declares resolution, sigma, depth, max_points, min_points, ground.cell, ground.window and the
  /// search's parameters in `t`, bound to the GridSettings member `grid` of S, with its values in
  /// S's defaults as the defaults.
  template <class S>
  static void declare(SettingsTable<S>& t, GridSettings S::*grid, const GridWords& words) {
    using G = GridSettings;
    t.add("resolution", "m", words.resolution, grid, &G::resolution).range(0.02, 5.0);
    t.add("sigma", "m", "standard deviation of the score kernel around occupied " + words.cell + "s", grid, &G::sigma)
        .range(0.01, 5.0);
    t.add("depth", "", "pyramid levels above the grid: root blocks of 2^depth " + words.cell + "s", grid, &G::depth)
        .range(1, words.max_depth);
    t.add("max_points", "", "scan " + words.cell + "s used by the search (regular stride)", grid, &G::max_points)
        .range(10, 100000);
    t.add("min_points", "", words.min_points, grid, &G::min_points).range(1, 100000);
    t.add("ground.cell", "m", "cell of the ground estimate", grid, &G::ground_cell).range(0.1, 20.0);
    t.add("ground.window", "", "cells on each side searched for the lowest point", grid, &G::ground_window).range(0, 50);
    SearchParams::declare(t, words.cell, words.axes, grid, &G::search);
  }

  GroundField::Settings ground(bool plane_fallback) const {
    GroundField::Settings g;
    g.cell = ground_cell;
    g.window = ground_window;
    g.plane_fallback = plane_fallback;
    return g;
  }

  DriverSettings driver(int num_threads) const {
    DriverSettings d;
    d.resolution = resolution;
    d.sigma = sigma;
    search.apply_to(d);
    d.num_threads = num_threads;
    return d;
  }
};

inline double elapsed_ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

/// An invalid-argument status naming the parameter's file and line.
inline Status invalid_param(const Config& node, const std::string& why) {
  return Status::error(Status::Code::kInvalidArgument, node.location().to_string() + ": " + why);
}

/// What every localize() checks first: that set_map() succeeded and that the scan has points.
inline Status check_localize(const std::string& module, bool ready, const PointCloud& scan) {
  if (!ready) return Status::error(Status::Code::kInvalidArgument, module + ": localize() before a successful set_map()");
  if (scan.empty()) return Status::error(Status::Code::kInsufficientData, module + ": the scan has no points");
  return Status::ok();
}

/// The pyramid for `key`: from its cache file under `cache_path` (none when empty) when the file
/// is there, whole and its extra bytes decode; otherwise made by `build` and written back with
/// `encode`'s extra bytes. A cache that cannot be used or written is a warning, never an error.
/// Returns whether it came from the cache.
template <int D, typename Build, typename Encode, typename Decode>
Result<bool> load_or_build_pyramid(const std::string& module, const std::string& cache_path, const std::string& key,
                                   bnb::Pyramid<D>& pyramid, Build&& build, Encode&& encode, Decode&& decode) {
  std::string file;
  if (!cache_path.empty()) {
    file = cache_file_name(cache_path, module, key);
    std::string extra;
    const Status loaded = load_pyramid<D>(file, key, pyramid, &extra);
    if (loaded && decode(extra)) {
      spdlog::info("{}: map pyramid loaded from {}", module, file);
      return true;
    }
    if (loaded.code() != Status::Code::kNotFound) {
      spdlog::warn("{}: cache {} not used ({}); rebuilding", module, file, loaded ? "bad extra data" : loaded.message());
    }
  }
  if (Status built = build(); !built) return built;
  if (!file.empty()) {
    const Status saved = save_pyramid<D>(file, key, pyramid, encode());
    if (!saved) spdlog::warn("{}: map cache not written: {}", module, saved.message());
  }
  return false;
}

}  // namespace tether::global
