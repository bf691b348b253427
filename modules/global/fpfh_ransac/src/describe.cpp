#include "describe.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>

namespace tether::global::fpfh {

std::vector<int> voxel_keypoints(const Points& points, double voxel) {
  const double inv = 1.0 / voxel;
  std::vector<std::pair<std::uint64_t, int>> keyed;
  keyed.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::uint64_t key = 0;
    for (int a = 0; a < 3; ++a) {
      const std::int64_t c = static_cast<std::int64_t>(std::floor(points[i][a] * inv)) + (1 << 20);
      key = (key << 21) | (static_cast<std::uint64_t>(std::clamp<std::int64_t>(c, 0, (1 << 21) - 1)));
    }
    keyed.emplace_back(key, static_cast<int>(i));
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<int> out;
  for (std::size_t b = 0; b < keyed.size();) {
    std::size_t e = b;
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (; e < keyed.size() && keyed[e].first == keyed[b].first; ++e) sum += points[keyed[e].second];
    const Eigen::Vector3f c = sum / static_cast<float>(e - b);
    int best = keyed[b].second;
    for (std::size_t j = b; j < e; ++j) {
      if ((points[keyed[j].second] - c).squaredNorm() < (points[best] - c).squaredNorm()) best = keyed[j].second;
    }
    out.push_back(best);
    b = e;
  }
  return out;
}

double thickness(const Points& points) {
  if (points.size() < 3) return 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points) mean += p.cast<double>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  cov /= static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(cov);
  return std::sqrt(std::max(0.0, e.eigenvalues()(0)));
}

bool usable(const Descriptor& d) {
  float sum = 0.0f;
  for (float v : d) {
    if (!std::isfinite(v)) return false;
    sum += v;
  }
  return sum > 0.0f;
}

Described describe(const Points& downsampled, double keypoint_voxel, std::size_t max_keypoints, double min_variation,
                   const FeatureSettings& f) {
  Described d;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<float> variation;
  const Points normals = estimate_normals(downsampled, f, &variation);
  std::vector<float> kept_variation;
  const auto t1 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < downsampled.size(); ++i) {
    if (!normals[i].allFinite()) continue;
    d.points.push_back(downsampled[i]);
    d.normals.push_back(normals[i]);
    kept_variation.push_back(variation[i]);
  }
  std::vector<int> keys(d.points.size());
  if (keypoint_voxel > 0.0) {
    keys = voxel_keypoints(d.points, keypoint_voxel);
  } else {
    std::iota(keys.begin(), keys.end(), 0);
  }
  // Planes describe nothing (every floor point looks alike): only keypoints with some shape.
  keys.erase(std::remove_if(keys.begin(), keys.end(),
                            [&](int k) { return kept_variation[static_cast<std::size_t>(k)] < min_variation; }),
             keys.end());
  if (max_keypoints > 0 && keys.size() > max_keypoints) {
    std::vector<int> strided(max_keypoints);
    for (std::size_t i = 0; i < max_keypoints; ++i) strided[i] = keys[i * keys.size() / max_keypoints];
    keys.swap(strided);
  }
  const std::vector<Descriptor> descriptors = compute_descriptors(d.points, d.normals, keys, f);
  spdlog::debug("fpfh_ransac: normals of {} points {:.0f} ms, {} descriptors {:.0f} ms", downsampled.size(),
                std::chrono::duration<double, std::milli>(t1 - t0).count(), keys.size(),
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (!usable(descriptors[i])) continue;
    d.keypoints.push_back(d.points[static_cast<std::size_t>(keys[i])]);
    d.descriptors.push_back(descriptors[i]);
  }
  return d;
}

}  // namespace tether::global::fpfh
