// What bbs2d and bbs4d share around the branch-and-bound: the score grid, scan downsampling, the
// yaw set, the search driver and the conversion of leaves into pose hypotheses.
#pragma once

#include "branch_and_bound.hpp"

#include <tether/config.hpp>
#include <tether/global_localizer.hpp>
#include <tether/params.hpp>
#include <tether/settings_table.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace tether::global {

template <int D>
using Index = bnb::Index<D>;

/// The cell of the first D coordinates of `p`.
template <int D>
Index<D> cell_of(const Eigen::Vector3d& p, double inv_resolution) {
  Index<D> i{};
  for (int a = 0; a < D; ++a) i[a] = static_cast<int>(std::floor(p[a] * inv_resolution));
  return i;
}

/// Score value of a point `d` metres from the nearest occupied cell: 255 exp(-d^2 / (2 sigma^2)),
/// cut at 2.5 sigma (Hess et al. smooth their probability grid the same way).
inline std::uint8_t kernel_value(double d, double sigma) {
  if (d > 2.5 * sigma) return 0;
  return static_cast<std::uint8_t>(std::lround(255.0 * std::exp(-0.5 * d * d / (sigma * sigma))));
}

/// The score grid of a set of occupied cells (unique or not).
template <int D>
bnb::Grid<D> make_score_grid(const std::vector<Index<D>>& occupied, double resolution, double sigma) {
  bnb::Grid<D> g;
  if (occupied.empty()) return g;
  const int r = std::max(1, static_cast<int>(std::ceil(2.5 * sigma / resolution)));
  Index<D> lo = occupied.front(), hi = occupied.front();
  for (const Index<D>& c : occupied) {
    for (int a = 0; a < D; ++a) {
      lo[a] = std::min(lo[a], c[a]);
      hi[a] = std::max(hi[a], c[a]);
    }
  }
  Index<D> first{}, cells{};
  for (int a = 0; a < D; ++a) {
    first[a] = lo[a] - r;
    cells[a] = hi[a] - lo[a] + 1 + 2 * r;
  }
  g.allocate(first, cells);
  // The kernel as (offset, value) pairs.
  std::vector<std::pair<Index<D>, std::uint8_t>> kernel;
  Index<D> o{};
  for (int a = 0; a < D; ++a) o[a] = -r;
  while (true) {
    double d2 = 0.0;
    for (int a = 0; a < D; ++a) d2 += static_cast<double>(o[a]) * o[a];
    const std::uint8_t v = kernel_value(std::sqrt(d2) * resolution, sigma);
    if (v > 0) kernel.emplace_back(o, v);
    int a = 0;
    for (; a < D; ++a) {
      if (++o[a] <= r) break;
      o[a] = -r;
    }
    if (a == D) break;
  }
  for (const Index<D>& c : occupied) {
    if (g.values[g.linear(c)] == 255) continue;  // already done (duplicates)
    for (const auto& [offset, value] : kernel) {
      Index<D> n = c;
      for (int a = 0; a < D; ++a) n[a] += offset[a];
      g.raise(n, value);
    }
  }
  return g;
}

/// One point per occupied cell of `points` (the mean of the cell's points), then at most
/// `max_points` of them taken at a regular stride.
template <int D>
std::vector<Eigen::Vector3d> downsample(const std::vector<Eigen::Vector3d>& points, double resolution, std::size_t max_points) {
  std::map<Index<D>, std::pair<Eigen::Vector3d, int>> cells;
  const double inv = 1.0 / resolution;
  for (const Eigen::Vector3d& p : points) {
    auto& [sum, n] = cells.try_emplace(cell_of<D>(p, inv), Eigen::Vector3d::Zero(), 0).first->second;
    sum += p;
    ++n;
  }
  std::vector<Eigen::Vector3d> all;
  all.reserve(cells.size());
  for (const auto& [cell, acc] : cells) all.push_back(acc.first / acc.second);
  if (max_points == 0 || all.size() <= max_points) return all;
  std::vector<Eigen::Vector3d> out;
  out.reserve(max_points);
  for (std::size_t i = 0; i < max_points; ++i) out.push_back(all[i * all.size() / max_points]);
  return out;
}

/// Settings of one search, in metres and radians.
struct DriverSettings {
  double resolution = 0.25;     ///< [m] cell of the finest level
  double yaw_step = 0.0;        ///< [rad] 0: from the resolution and the scan's extent (Hess et al., Eq. 7)
  double min_score = 0.1;       ///< [0, 1]
  double relative_score = 0.0;  ///< hypotheses other than the best score above this fraction of it
  double nms_distance = 2.0;    ///< [m]
  double nms_yaw = 0.35;        ///< [rad]
  double overlap_distance =
      0.0;              ///< [m] a point overlaps the map within this distance of an occupied cell (0: one cell diagonal)
  double sigma = 0.25;  ///< [m] of the score kernel
  int num_threads = 1;  ///< threads of the branch-and-bound
};

/// The search parameters bbs2d and bbs4d share, in the units the user writes (degrees).
struct SearchParams {
  double yaw_step_deg = 0.0;     ///< [deg] 0 = automatic (auto_yaw_step)
  double relative_score = 0.75;  ///< other hypotheses score above this fraction of the best
  double min_score = 0.1;        ///< hypotheses must score above this (mean kernel value, [0, 1])
  double nms_distance = 2.0;     ///< [m] hypotheses closer than this...
  double nms_yaw_deg = 20.0;     ///< [deg] ...and closer than this in yaw are one

  /// Declares yaw_step, relative_score, min_score, nms.distance and nms.yaw in `t`, bound to the
  /// SearchParams that `outer` (member pointers, outermost first) lead to in S, with its values
  /// in S's defaults; `cell` and `axes` name the grid's element and the suppression's axes in the docs.
  template <class S, class... Outer>
  static void declare(SettingsTable<S>& t, const std::string& cell, const std::string& axes, Outer... outer) {
    using P = SearchParams;
    t.add("yaw_step", "deg", "yaw resolution; 0 = the farthest point moves one " + cell + " (Hess)", outer..., &P::yaw_step_deg)
        .range(0.0, 45.0);
    t.add("relative_score", "", "hypotheses after the best score above this fraction of it (prunes the search; 0 = any)",
          outer..., &P::relative_score)
        .range(0.0, 1.0);
    t.add("min_score", "", "hypotheses score above this (mean score-grid value, 0..1)", outer..., &P::min_score).range(0.0, 1.0);
    t.add("nms.distance", "m", "hypotheses closer than this in " + axes + "...", outer..., &P::nms_distance).range(0.0, 1000.0);
    t.add("nms.yaw", "deg", "...and in yaw are one (the better is kept)", outer..., &P::nms_yaw_deg).range(0.0, 180.0);
  }

  /// Into the search driver's settings (radians).
  void apply_to(DriverSettings& d) const {
    d.yaw_step = yaw_step_deg * M_PI / 180.0;
    d.min_score = min_score;
    d.relative_score = relative_score;
    d.nms_distance = nms_distance;
    d.nms_yaw = nms_yaw_deg * M_PI / 180.0;
  }
};

/// Yaw step of Hess et al. (Eq. 7): the farthest point moves by at most one cell; at most 1 deg,
/// so that short-range scans (depth cameras) still resolve yaw well within 2 deg.
inline double auto_yaw_step(const std::vector<Eigen::Vector3d>& points, double resolution) {
  constexpr double kMaxStep = M_PI / 180.0;
  double d_max = 0.0;
  for (const Eigen::Vector3d& p : points) d_max = std::max(d_max, std::hypot(p.x(), p.y()));
  if (d_max <= resolution) return kMaxStep;
  const double step = std::acos(std::max(-1.0, 1.0 - resolution * resolution / (2.0 * d_max * d_max)));
  return std::clamp(step, 1e-3, kMaxStep);
}

/// Searches the pose of `points` (gravity-aligned, at the sensor) in `window` [cells] of `pyramid`.
/// The z of the hypotheses is 0 for D = 2 (the caller sets it).
template <int D>
std::vector<PoseHypothesis> search(const bnb::Pyramid<D>& pyramid, const std::vector<Eigen::Vector3d>& points, Index<D> lo,
                                   Index<D> hi, const GlobalSearchHint& hint, std::size_t max_hypotheses, const DriverSettings& s,
                                   bnb::SearchStats* stats = nullptr) {
  const double inv = 1.0 / s.resolution;
  bnb::SearchSpace<D> space;
  space.lo = lo;
  space.hi = hi;
  if (hint.has_position && hint.radius > 0.0) {
    space.has_circle = true;
    space.center_x = hint.position.x() * inv;
    space.center_y = hint.position.y() * inv;
    space.radius = hint.radius * inv;
    space.lo[0] = std::max(lo[0], static_cast<int>(std::floor(space.center_x - space.radius)));
    space.hi[0] = std::min(hi[0], static_cast<int>(std::ceil(space.center_x + space.radius)));
    space.lo[1] = std::max(lo[1], static_cast<int>(std::floor(space.center_y - space.radius)));
    space.hi[1] = std::min(hi[1], static_cast<int>(std::ceil(space.center_y + space.radius)));
  }
  const double step = s.yaw_step > 0.0 ? s.yaw_step : auto_yaw_step(points, s.resolution);
  const std::size_t n = static_cast<std::size_t>(std::ceil(2.0 * M_PI / step));
  for (std::size_t k = 0; k < n; ++k) {
    const double yaw = 2.0 * M_PI * static_cast<double>(k) / static_cast<double>(n);
    space.yaws.push_back(yaw);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    std::vector<Index<D>> cells;
    cells.reserve(points.size());
    for (const Eigen::Vector3d& p : points) cells.push_back(cell_of<D>(R * p, inv));
    space.points.push_back(std::move(cells));
  }
  bnb::SearchSettings settings;
  settings.min_score = s.min_score;
  settings.relative_score = s.relative_score;
  settings.max_hypotheses = std::max<std::size_t>(1, max_hypotheses);
  settings.nms_distance = s.nms_distance * inv;
  settings.nms_yaw = s.nms_yaw;
  bnb::BranchAndBound<D> bb(pyramid, space, settings, s.num_threads);
  const std::vector<bnb::Leaf<D>> leaves = bb.run(stats);

  const bnb::Grid<D>& base = pyramid.levels.front();
  // Default: the point's cell touches an occupied cell (diagonals included).
  const double overlap_distance =
      s.overlap_distance > 0.0 ? s.overlap_distance : s.resolution * std::sqrt(static_cast<double>(D));
  const std::uint8_t overlap_value = std::max<std::uint8_t>(1, kernel_value(overlap_distance, s.sigma));
  std::vector<PoseHypothesis> out;
  for (const bnb::Leaf<D>& leaf : leaves) {
    PoseHypothesis h;
    const double yaw = space.yaws[leaf.yaw];
    h.T_world_imu.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (int a = 0; a < D; ++a) h.T_world_imu.translation()[a] = leaf.t[a] * s.resolution;
    h.score = leaf.score;
    std::size_t hits = 0;
    for (const Index<D>& c : space.points[leaf.yaw]) {
      Index<D> w = c;
      for (int a = 0; a < D; ++a) w[a] += leaf.t[a];
      if (base.at(w) >= overlap_value) ++hits;
    }
    h.overlap = points.empty() ? 0.0 : static_cast<double>(hits) / static_cast<double>(points.size());
    out.push_back(h);
  }
  return out;
}

}  // namespace tether::global
