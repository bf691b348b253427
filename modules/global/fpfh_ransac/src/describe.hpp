// The described surface of a map or a scan, for fpfh_ransac: normals, keypoints (one per voxel,
// only where the surface has shape) and their FPFH descriptors; and the scan's thickness, the
// test that rejects planar scans before any sampling.
#pragma once

#include "features.hpp"

#include <cstddef>
#include <vector>

namespace tether::global::fpfh {

/// Per voxel of `voxel`, the point nearest the voxel's centroid (indices, ordered by voxel).
std::vector<int> voxel_keypoints(const Points& points, double voxel);

/// Square root of the smallest eigenvalue of the points' covariance [m].
double thickness(const Points& points);

/// A descriptor with finite, not all zero, bins.
bool usable(const Descriptor& d);

/// The surface (points with normals), the keypoints and their descriptors, of a map or a scan.
struct Described {
  Points points, normals;
  Points keypoints;
  std::vector<Descriptor> descriptors;
};

/// Normals of `downsampled`, then descriptors at one keypoint per `keypoint_voxel` (every point
/// when 0) whose surface variation is at least `min_variation`, at most `max_keypoints` of them
/// (0: no limit), strided evenly; keypoints whose descriptor is not usable are dropped.
Described describe(const Points& downsampled, double keypoint_voxel, std::size_t max_keypoints, double min_variation,
                   const FeatureSettings& f);

}  // namespace tether::global::fpfh
