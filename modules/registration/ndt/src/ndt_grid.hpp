// The NDT target: a grid of cells of edge r, each with the normal distribution of its points
// (Biber and Strasser 2003; Magnusson 2009), stored as mean and inverse covariance.
#pragma once

#include <tether/voxel_hash.hpp>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <cstdint>
#include <vector>

namespace tether::ndt {

/// One resolution of an NDT grid, ready for lookups.
struct NdtLevel {
  double resolution = 1.0;                  ///< [m] cell edge
  double inv_resolution = 1.0;              ///< [1/m]
  VoxelIndex index;                         ///< cell key -> slot
  std::vector<std::uint64_t> keys;          ///< per slot
  std::vector<Eigen::Vector3d> means;       ///< [m] per slot
  std::vector<Eigen::Matrix3d> inv_covs;    ///< [1/m^2] per slot, regularized

  std::size_t size() const { return means.size(); }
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
  double resolution = 1.0;                  ///< [m]
  VoxelIndex index;
  std::vector<std::uint64_t> keys;
  std::vector<Eigen::Vector3d> origins;     ///< first point of each cell
  std::vector<Eigen::Vector3d> sums;        ///< sum of (p - origin)
  std::vector<Eigen::Matrix3d> sum_squares; ///< sum of (p - origin)(p - origin)^T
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
    level.index.rebuild(level.keys);
    return level;
  }

  /// Drops cells whose last point arrived before `oldest_kept`.
  void drop_before(std::uint64_t oldest_kept) {
    std::size_t out = 0;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      if (last_touched[i] < oldest_kept) continue;
      keys[out] = keys[i];
      origins[out] = origins[i];
      sums[out] = sums[i];
      sum_squares[out] = sum_squares[i];
      counts[out] = counts[i];
      last_touched[out] = last_touched[i];
      ++out;
    }
    keys.resize(out);
    origins.resize(out);
    sums.resize(out);
    sum_squares.resize(out);
    counts.resize(out);
    last_touched.resize(out);
    index.rebuild(keys);
  }
};

}  // namespace tether::ndt
