// The NDT target: a grid of cells of edge r, each with the normal distribution of its points
// (Biber and Strasser 2003; Magnusson 2009), stored as mean and inverse covariance. A cell that
// holds parallel surfaces (both faces of a thin wall) holds one distribution per surface.
#pragma once

#include <tether/surface_layers.hpp>
#include <tether/voxel_hash.hpp>

#include <voxel_registration.hpp>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

namespace tether::ndt {

/// One resolution of an NDT grid, ready for lookups.
struct NdtLevel {
  double resolution = 1.0;                ///< [m] cell edge
  double inv_resolution = 1.0;            ///< [1/m]
  VoxelIndex index;                       ///< cell key -> cell slot
  std::vector<std::uint64_t> keys;        ///< per cell slot
  std::vector<std::uint32_t> first;       ///< per cell slot + 1: its distributions are [first[c], first[c + 1])
  std::vector<Eigen::Vector3d> means;     ///< [m] per distribution
  std::vector<Eigen::Matrix3d> inv_covs;  ///< [1/m^2] per distribution, regularized

  std::size_t size() const { return keys.size(); }

  /// One distribution per cell: first = 0, 1, ..., n.
  void one_distribution_per_cell() {
    first.resize(keys.size() + 1);
    std::iota(first.begin(), first.end(), 0u);
  }
};

/// How cell covariances are made well-conditioned: eigenvalues below `eigenvalue_ratio` times
/// the largest are raised to it (as PCL and Magnusson do), so flat cells stay flat but finite.
inline bool regularized_inverse(const Eigen::Matrix3d& C, double eigenvalue_ratio, Eigen::Matrix3d& inv) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(C);
  Eigen::Vector3d values = solver.eigenvalues();
  if (!(values[2] > 1e-12)) return false;  // all points of the cell coincide
  values = values.cwiseMax(eigenvalue_ratio * values[2]);
  inv = solver.eigenvectors() * values.cwiseInverse().asDiagonal() * solver.eigenvectors().transpose();
  return inv.allFinite();
}

/// Running point statistics per cell. Sums are taken relative to the cell's first point, so
/// that large map coordinates do not eat the covariance's precision.
struct CellAccumulator {
  double resolution = 1.0;  ///< [m]
  VoxelIndex index;
  std::vector<std::uint64_t> keys;
  std::vector<Eigen::Vector3d> origins;      ///< first point of each cell
  std::vector<Eigen::Vector3d> sums;         ///< sum of (p - origin)
  std::vector<Eigen::Matrix3d> sum_squares;  ///< sum of (p - origin)(p - origin)^T
  std::vector<std::uint32_t> counts;
  std::vector<std::uint64_t> last_touched;  ///< insertion counter when a point last arrived

  bool add(const Eigen::Vector3d& p, std::uint64_t stamp) {
    std::uint64_t key;
    if (!voxel_key(p, 1.0 / resolution, key)) return false;
    bool inserted = false;
    const std::int32_t slot = index.insert(key, static_cast<std::int32_t>(keys.size()), inserted);
    if (inserted) {
      keys.push_back(key);
      origins.push_back(p);
      sums.push_back(Eigen::Vector3d::Zero());
      sum_squares.push_back(Eigen::Matrix3d::Zero());
      counts.push_back(1);
      last_touched.push_back(stamp);
      return true;
    }
    const Eigen::Vector3d d = p - origins[slot];
    sums[slot] += d;
    sum_squares[slot] += d * d.transpose();
    ++counts[slot];
    last_touched[slot] = stamp;
    return true;
  }

  /// Cells with at least `min_points` points and a usable covariance.
  NdtLevel finalize(std::uint32_t min_points, double eigenvalue_ratio) const {
    NdtLevel level;
    level.resolution = resolution;
    level.inv_resolution = 1.0 / resolution;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      const std::uint32_t n = counts[i];
      if (n < min_points || n < 2) continue;
      const Eigen::Vector3d mean = sums[i] / n;
      const Eigen::Matrix3d C = (sum_squares[i] - n * mean * mean.transpose()) / (n - 1.0);
      Eigen::Matrix3d inv;
      if (!regularized_inverse(C, eigenvalue_ratio, inv)) continue;
      level.keys.push_back(keys[i]);
      level.means.push_back(origins[i] + mean);
      level.inv_covs.push_back(inv);
    }
    level.one_distribution_per_cell();
    level.index.rebuild(level.keys);
    return level;
  }

  /// Drops cells whose last point arrived before `oldest_kept`.
  void drop_before(std::uint64_t oldest_kept) {
    std::vector<bool> keep(keys.size());
    for (std::size_t i = 0; i < keys.size(); ++i) keep[i] = last_touched[i] >= oldest_kept;
    registration::keep_where(keep, keys, origins, sums, sum_squares, counts, last_touched);
    index.rebuild(keys);
  }
};

/// Mean and regularized inverse covariance of `points` (at least 2); false when degenerate.
inline bool distribution_of(const std::vector<Eigen::Vector3d>& points, double eigenvalue_ratio, Eigen::Vector3d& mean,
                            Eigen::Matrix3d& inv) {
  if (points.size() < 2) return false;
  const Eigen::Vector3d origin = points.front();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_squares = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) {
    sum += p - origin;
    sum_squares += (p - origin) * (p - origin).transpose();
  }
  const double n = static_cast<double>(points.size());
  const Eigen::Vector3d offset = sum / n;
  const Eigen::Matrix3d C = (sum_squares - n * offset * offset.transpose()) / (n - 1.0);
  mean = origin + offset;
  return regularized_inverse(C, eigenvalue_ratio, inv);
}

/// Normals of the points of one cell (zero where unknown): the thinnest direction of the points
/// in each sub-cell of edge `edge` [m], where those points are flat.
inline void sub_cell_normals(const std::vector<Eigen::Vector3d>& points, double edge, std::vector<Eigen::Vector3d>& normals) {
  const Eigen::Vector3d origin = points.front();
  VoxelIndex index;
  std::vector<std::uint64_t> keys;
  std::vector<std::int32_t> sub(points.size(), -1);
  std::vector<int> counts;
  std::vector<Eigen::Vector3d> sums;
  std::vector<Eigen::Matrix3d> outers;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d q = points[i] - origin;
    std::uint64_t key;
    if (!voxel_key(q, 1.0 / edge, key)) continue;
    bool inserted = false;
    sub[i] = index.insert(key, static_cast<std::int32_t>(keys.size()), inserted);
    if (inserted) {
      keys.push_back(key);
      counts.push_back(0);
      sums.push_back(Eigen::Vector3d::Zero());
      outers.push_back(Eigen::Matrix3d::Zero());
    }
    sums[sub[i]] += q;
    outers[sub[i]] += q * q.transpose();
    ++counts[sub[i]];
  }
  std::vector<Eigen::Vector3d> sub_normal(counts.size(), Eigen::Vector3d::Zero());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  for (std::size_t c = 0; c < counts.size(); ++c) {
    if (counts[c] < 4) continue;
    const Eigen::Vector3d mean = sums[c] / counts[c];
    solver.computeDirect(outers[c] / counts[c] - mean * mean.transpose());
    const Eigen::Vector3d values = solver.eigenvalues();
    if (values[0] < 0.1 * values[1]) sub_normal[c] = solver.eigenvectors().col(0);
  }
  normals.assign(points.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (sub[i] >= 0) normals[i] = sub_normal[static_cast<std::size_t>(sub[i])];
  }
}

/// `merged` (one distribution per cell, from `points`) with every cell that holds parallel
/// surfaces split into one distribution per surface; the other cells are kept as they are.
inline NdtLevel split_surface_layers(const NdtLevel& merged, const std::vector<Eigen::Vector3d>& points, double eigenvalue_ratio,
                                     const SurfaceLayerSettings& settings) {
  const std::size_t num_cells = merged.size();
  const VoxelMembers grouped = voxel_members(points, merged.index, num_cells, merged.inv_resolution);
  const std::vector<std::uint32_t>& start = grouped.start;
  const std::vector<std::uint32_t>& members = grouped.members;

  NdtLevel level;
  level.resolution = merged.resolution;
  level.inv_resolution = merged.inv_resolution;
  level.keys = merged.keys;
  level.first.reserve(num_cells + 1);
  level.first.push_back(0);
  std::vector<Eigen::Vector3d> cell_points;
  std::vector<Eigen::Vector3d> normals;
  std::vector<std::uint32_t> labels;
  std::vector<std::vector<Eigen::Vector3d>> layers;
  for (std::size_t c = 0; c < num_cells; ++c) {
    const std::uint32_t begin = start[c];
    const std::uint32_t count = start[c + 1] - begin;
    const std::size_t before = level.means.size();
    if (count >= 2 * settings.min_samples) {
      cell_points.clear();
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (std::uint32_t j = 0; j < count; ++j) {
        cell_points.push_back(points[members[begin + j]]);
        mean += cell_points.back();
      }
      mean /= count;
      Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
      for (const Eigen::Vector3d& p : cell_points) scatter += (p - mean) * (p - mean).transpose();
      scatter /= count;
      std::size_t num_layers = 1;
      if (may_hold_layers(scatter, settings)) {
        // Normals from patches a few gaps wide (at most a quarter of the cell): small enough to
        // be flat, large enough to hold a handful of points.
        sub_cell_normals(cell_points, std::min(0.25 * merged.resolution, 5.0 * settings.min_gap), normals);
        num_layers = label_surface_layers(cell_points, normals, settings, labels);
      }
      if (num_layers > 1) {
        layers.assign(num_layers, {});
        for (std::uint32_t j = 0; j < count; ++j) layers[labels[j]].push_back(cell_points[j]);
        for (const std::vector<Eigen::Vector3d>& layer : layers) {
          Eigen::Vector3d layer_mean;
          Eigen::Matrix3d inv;
          if (layer.size() < settings.min_samples || !distribution_of(layer, eigenvalue_ratio, layer_mean, inv)) continue;
          level.means.push_back(layer_mean);
          level.inv_covs.push_back(inv);
        }
      }
    }
    if (level.means.size() == before) {
      level.means.push_back(merged.means[c]);
      level.inv_covs.push_back(merged.inv_covs[c]);
    }
    level.first.push_back(static_cast<std::uint32_t>(level.means.size()));
  }
  level.index.rebuild(level.keys);
  return level;
}

}  // namespace tether::ndt
