// A downsampled point set for the feature-based global localizers (fpfh_ransac, scan_context):
// one point per occupied voxel, the mean of its points, in voxel order, so that the result does
// not depend on the input's order within a voxel's key.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace tether::global {

/// One point per occupied voxel of edge `voxel` (the mean of its points), ordered by voxel;
/// non-finite points are left out. Coordinates beyond +-2^20 voxels share the edge voxels.
inline std::vector<Eigen::Vector3f> voxel_downsample(const std::vector<Eigen::Vector3f>& points, double voxel) {
  const double inv = 1.0 / voxel;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;
  keyed.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!p.allFinite()) continue;
    std::uint64_t key = 0;
    for (int a = 0; a < 3; ++a) {
      const std::int64_t c = static_cast<std::int64_t>(std::floor(p[a] * inv)) + (1 << 20);
      key = (key << 21) | static_cast<std::uint64_t>(std::clamp<std::int64_t>(c, 0, (1 << 21) - 1));
    }
    keyed.emplace_back(key, static_cast<std::uint32_t>(i));
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<Eigen::Vector3f> out;
  for (std::size_t b = 0; b < keyed.size();) {
    std::size_t e = b;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (; e < keyed.size() && keyed[e].first == keyed[b].first; ++e) sum += points[keyed[e].second].cast<double>();
    out.push_back((sum / static_cast<double>(e - b)).cast<float>());
    b = e;
  }
  return out;
}

}  // namespace tether::global
