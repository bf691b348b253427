// What fpfh_ransac needs from PCL, behind plain Eigen/std types: surface normals, FPFH
// descriptors (Rusu et al., "Fast Point Feature Histograms (FPFH) for 3D Registration", ICRA 2009)
// and k-nearest-neighbour searches in 3D and in descriptor space. PCL stays inside features.cpp,
// the one translation unit that includes it.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <memory>
#include <vector>

namespace tether::global::fpfh {

constexpr int kBins = 33;  ///< FPFH: three angle features, 11 bins each
using Descriptor = std::array<float, kBins>;
using Points = std::vector<Eigen::Vector3f>;

struct FeatureSettings {
  double normal_radius = 0.6;   ///< [m] neighbourhood of a normal
  double feature_radius = 1.5;  ///< [m] neighbourhood of a descriptor (and of the normal orientation)
  int num_threads = 1;          ///< OpenMP threads of PCL's estimators
};

/// Unit normals of `points` (radius search). Each is turned so that it points to the side of
/// the centroid of the points within `feature_radius` (the open side of a corner, the same in a
/// scan and in the map, wherever either was taken from); where that centroid lies in the plane,
/// it points up. The rule needs neither a viewpoint nor the yaw, so a scan and the map agree.
/// Points with too few neighbours get a non-finite normal. `variation` (if given) gets each
/// point's surface variation at `feature_radius`, the smallest eigenvalue of its neighbourhood's
/// covariance over their sum (0 on a plane, 1/3 at most): how much there is to describe.
Points estimate_normals(const Points& points, const FeatureSettings& s, std::vector<float>* variation = nullptr);

/// FPFH descriptors of points[keypoints[i]], over the surface `points` with `normals` (points
/// whose normal is not finite must have been removed). A descriptor that could not be computed
/// (too few neighbours) has non-finite bins.
std::vector<Descriptor> compute_descriptors(const Points& points, const Points& normals, const std::vector<int>& keypoints,
                                            const FeatureSettings& s);

/// Exact k-nearest-neighbour search among descriptors.
class DescriptorIndex {
 public:
  DescriptorIndex();
  ~DescriptorIndex();
  DescriptorIndex(DescriptorIndex&&) noexcept;
  DescriptorIndex& operator=(DescriptorIndex&&) noexcept;

  /// Indexes descriptors[subset[i]] (all of them when `subset` is null).
  void build(const std::vector<Descriptor>& descriptors, const std::vector<int>* subset = nullptr);
  std::size_t size() const;
  /// The `k` nearest to `query`, as indices into the descriptors given to build(), nearest first.
  void knn(const Descriptor& query, int k, std::vector<int>& indices) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Exact nearest-neighbour search among 3D points.
class PointIndex {
 public:
  PointIndex();
  ~PointIndex();
  PointIndex(PointIndex&&) noexcept;
  PointIndex& operator=(PointIndex&&) noexcept;

  void build(const Points& points);
  std::size_t size() const;
  /// The nearest point to `query` closer than `max_distance`: its index, or -1.
  int nearest(const Eigen::Vector3f& query, float max_distance, float& squared_distance) const;
  /// Indices of the points within `radius` of `query`.
  void radius(const Eigen::Vector3f& query, float radius, std::vector<int>& indices) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tether::global::fpfh
