// The VGICP target: voxels of resolution r, each holding the mean of its points' means and the
// mean of their covariances (paper, Sec. "Point Cloud Registration Factor").
#pragma once

#include <tether/voxel_hash.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace tether::vgicp {

/// One resolution of a Gaussian voxel map, ready for lookups.
struct VoxelLevel {
  double resolution = 1.0;                ///< [m] voxel edge
  double inv_resolution = 1.0;            ///< [1/m]
  VoxelIndex index;                       ///< voxel key -> slot
  std::vector<std::uint64_t> keys;        ///< per slot
  std::vector<Eigen::Vector3d> means;     ///< [m] per slot, target frame
  std::vector<Eigen::Matrix3d> covs;      ///< [m^2] per slot

  std::size_t size() const { return means.size(); }
};

/// Running sums of the Gaussians that fell into each voxel.
struct VoxelAccumulator {
  double resolution = 1.0;                ///< [m]
  VoxelIndex index;
  std::vector<std::uint64_t> keys;
  std::vector<Eigen::Vector3d> sum_means;
  std::vector<Eigen::Matrix3d> sum_covs;
  std::vector<std::uint32_t> counts;
  std::vector<std::uint64_t> last_touched;  ///< insertion counter when a Gaussian last arrived
  bool with_spread = false;                 ///< also track the scatter of the means (coarse levels)
  std::vector<Eigen::Matrix3d> sum_outer;   ///< sum of (mean - first mean)(...)^T when with_spread
  std::vector<Eigen::Vector3d> firsts;      ///< first mean per voxel when with_spread

  /// Adds one Gaussian (mean, covariance, in the map frame); false when outside the key range.
  bool add(const Eigen::Vector3d& mean, const Eigen::Matrix3d& cov, std::uint64_t stamp) {
    std::uint64_t key;
    if (!voxel_key(mean, 1.0 / resolution, key)) return false;
    bool inserted = false;
    const std::int32_t slot = index.insert(key, static_cast<std::int32_t>(keys.size()), inserted);
    if (inserted) {
      keys.push_back(key);
      sum_means.push_back(mean);
      sum_covs.push_back(cov);
      counts.push_back(1);
      last_touched.push_back(stamp);
      if (with_spread) {
        firsts.push_back(mean);
        sum_outer.push_back(Eigen::Matrix3d::Zero());
      }
    } else {
      if (with_spread) {
        const Eigen::Vector3d d = mean - firsts[slot];
        sum_outer[slot] += d * d.transpose();
      }
      sum_means[slot] += mean;
      sum_covs[slot] += cov;
      ++counts[slot];
      last_touched[slot] = stamp;
    }
    return true;
  }

  /// The finalized level: voxels with at least `min_points` Gaussians.
  VoxelLevel finalize(std::uint32_t min_points) const {
    VoxelLevel level;
    level.resolution = resolution;
    level.inv_resolution = 1.0 / resolution;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      if (counts[i] < min_points) continue;
      const double inv_n = 1.0 / counts[i];
      level.keys.push_back(keys[i]);
      level.means.push_back(sum_means[i] * inv_n);
      Eigen::Matrix3d cov = sum_covs[i] * inv_n;
      if (with_spread) {
        // A coarse voxel is as wide as the points it holds, which widens the basin of align().
        const Eigen::Vector3d offset = sum_means[i] * inv_n - firsts[i];
        cov += sum_outer[i] * inv_n - offset * offset.transpose();
      }
      level.covs.push_back(cov);
    }
    level.index.rebuild(level.keys);
    return level;
  }

  /// Drops voxels whose last Gaussian arrived before `oldest_kept`.
  void drop_before(std::uint64_t oldest_kept) {
    std::size_t out = 0;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      if (last_touched[i] < oldest_kept) continue;
      keys[out] = keys[i];
      sum_means[out] = sum_means[i];
      sum_covs[out] = sum_covs[i];
      counts[out] = counts[i];
      last_touched[out] = last_touched[i];
      ++out;
    }
    keys.resize(out);
    sum_means.resize(out);
    sum_covs.resize(out);
    counts.resize(out);
    last_touched.resize(out);
    index.rebuild(keys);
  }
};

}  // namespace tether::vgicp
