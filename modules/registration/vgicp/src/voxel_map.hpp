// The VGICP target: voxels of resolution r, each holding the mean of its points' means and the
// mean of their covariances (paper, Sec. "Point Cloud Registration Factor"). A voxel that holds
// parallel surfaces (both faces of a thin wall) holds one such Gaussian per surface.
#pragma once

#include <tether/surface_layers.hpp>
#include <tether/voxel_hash.hpp>

#include <voxel_registration.hpp>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <cstdint>
#include <numeric>
#include <vector>

namespace tether::vgicp {

/// One resolution of a Gaussian voxel map, ready for lookups.
struct VoxelLevel {
  double resolution = 1.0;             ///< [m] voxel edge
  double inv_resolution = 1.0;         ///< [1/m]
  VoxelIndex index;                    ///< voxel key -> voxel slot
  std::vector<std::uint64_t> keys;     ///< per voxel slot
  std::vector<std::uint32_t> first;    ///< per voxel slot + 1: its Gaussians are [first[v], first[v + 1])
  std::vector<Eigen::Vector3d> means;  ///< [m] per Gaussian, target frame
  std::vector<Eigen::Matrix3d> covs;   ///< [m^2] per Gaussian
  /// [1/m^2] per Gaussian of a voxel with several (identity elsewhere): picks the surface a point
  /// belongs to with one product instead of a fused inverse per candidate.
  std::vector<Eigen::Matrix3d> selectors;

  std::size_t size() const { return keys.size(); }

  /// Fills `selectors` from `covs` and `first`.
  void prepare_selectors() {
    selectors.assign(covs.size(), Eigen::Matrix3d::Identity());
    for (std::size_t v = 0; v + 1 < first.size(); ++v) {
      if (first[v + 1] - first[v] < 2) continue;
      for (std::uint32_t g = first[v]; g < first[v + 1]; ++g) {
        const Eigen::Matrix3d inverse = covs[g].inverse();
        if (inverse.allFinite()) selectors[g] = inverse;
      }
    }
  }

  /// One Gaussian per voxel: first = 0, 1, ..., n.
  void one_gaussian_per_voxel() {
    first.resize(keys.size() + 1);
    std::iota(first.begin(), first.end(), 0u);
  }
};

/// Running sums of the Gaussians that fell into each voxel.
struct VoxelAccumulator {
  double resolution = 1.0;  ///< [m]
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
    level.one_gaussian_per_voxel();
    level.index.rebuild(level.keys);
    return level;
  }

  /// Drops voxels whose last Gaussian arrived before `oldest_kept` (with_spread is for one-shot
  /// levels, which are never pruned).
  void drop_before(std::uint64_t oldest_kept) {
    std::vector<bool> keep(keys.size());
    for (std::size_t i = 0; i < keys.size(); ++i) keep[i] = last_touched[i] >= oldest_kept;
    registration::keep_where(keep, keys, sum_means, sum_covs, counts, last_touched);
    index.rebuild(keys);
  }
};

/// `merged` (one Gaussian per voxel, from `means` and `covs`) with every voxel that holds parallel
/// surfaces split into one Gaussian per surface; the other voxels are kept as they are. With
/// `with_spread` (coarse levels), each surface's Gaussian also spans the scatter of its means.
inline VoxelLevel split_surface_layers(const VoxelLevel& merged, const std::vector<Eigen::Vector3d>& means,
                                       const std::vector<Eigen::Matrix3d>& covs, const SurfaceLayerSettings& settings,
                                       bool with_spread) {
  const std::size_t num_voxels = merged.size();
  const VoxelMembers grouped = voxel_members(means, merged.index, num_voxels, merged.inv_resolution);
  const std::vector<std::uint32_t>& start = grouped.start;
  const std::vector<std::uint32_t>& members = grouped.members;

  VoxelLevel level;
  level.resolution = merged.resolution;
  level.inv_resolution = merged.inv_resolution;
  level.keys = merged.keys;
  level.first.reserve(num_voxels + 1);
  level.first.push_back(0);
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3d> normals;
  std::vector<std::uint32_t> labels;
  for (std::size_t v = 0; v < num_voxels; ++v) {
    const std::uint32_t begin = start[v];
    const std::uint32_t count = start[v + 1] - begin;
    std::size_t num_layers = 1;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    if (count >= 2 * settings.min_samples) {
      positions.clear();
      for (std::uint32_t j = 0; j < count; ++j) {
        positions.push_back(means[members[begin + j]]);
        mean += positions.back();
      }
      mean /= count;
      Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
      for (const Eigen::Vector3d& p : positions) scatter += (p - mean) * (p - mean).transpose();
      scatter /= count;
      if (may_hold_layers(scatter, settings)) {
        normals.clear();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
        for (std::uint32_t j = 0; j < count; ++j) {
          solver.computeDirect(covs[members[begin + j]]);
          // A normal only where the neighbourhood is flat; a rounder one says nothing.
          const Eigen::Vector3d values = solver.eigenvalues();
          normals.push_back(values[0] < 0.1 * values[1] ? Eigen::Vector3d(solver.eigenvectors().col(0))
                                                        : Eigen::Vector3d::Zero());
        }
        num_layers = label_surface_layers(positions, normals, settings, labels);
      }
    }
    if (num_layers == 1) {
      level.means.push_back(merged.means[v]);
      level.covs.push_back(merged.covs[v]);
    } else {
      std::vector<Eigen::Vector3d> sum_means(num_layers, Eigen::Vector3d::Zero());
      std::vector<Eigen::Matrix3d> sum_covs(num_layers, Eigen::Matrix3d::Zero());
      std::vector<Eigen::Matrix3d> sum_outer(num_layers, Eigen::Matrix3d::Zero());
      std::vector<std::uint32_t> counts(num_layers, 0);
      for (std::uint32_t j = 0; j < count; ++j) {
        const std::uint32_t i = members[begin + j];
        const Eigen::Vector3d d = means[i] - mean;  // relative to the voxel's mean, for precision
        sum_means[labels[j]] += d;
        sum_covs[labels[j]] += covs[i];
        sum_outer[labels[j]] += d * d.transpose();
        ++counts[labels[j]];
      }
      for (std::size_t l = 0; l < num_layers; ++l) {
        if (counts[l] == 0) continue;
        const Eigen::Vector3d offset = sum_means[l] / counts[l];
        Eigen::Matrix3d cov = sum_covs[l] / counts[l];
        if (with_spread) cov += sum_outer[l] / counts[l] - offset * offset.transpose();
        level.means.push_back(mean + offset);
        level.covs.push_back(cov);
      }
    }
    level.first.push_back(static_cast<std::uint32_t>(level.means.size()));
  }
  level.index.rebuild(level.keys);
  level.prepare_selectors();
  return level;
}

}  // namespace tether::vgicp
