// The Scan Context descriptor (Kim and Kim, IROS 2018) as scan_context uses it: a polar grid of
// rings x sectors bins around a sensor position, each bin holding the greatest height above the
// ground under the sensor; its ring key; and the column-shift distance that gives the yaw.
#pragma once

#include "point_grid.hpp"

#include <cstddef>
#include <vector>

namespace tether::global::scan_context {

/// The geometry of a descriptor.
struct DescriptorShape {
  int rings = 20;
  int sectors = 60;
  double max_radius = 20.0;    ///< [m]
  double max_height = 10.0;    ///< [m] above the ground: higher points are ignored
  double sensor_height = 1.3;  ///< [m] above the ground: occlusion clears a sector's rings behind a taller bin
  bool occlusion = true;

  std::size_t cells() const { return static_cast<std::size_t>(rings) * static_cast<std::size_t>(sectors); }
};

/// The descriptor (ring-major: rings x sectors) of `points` around `origin`, whose z is the
/// ground under the sensor: per bin the greatest height above it (0: empty bin).
std::vector<float> describe(const Points& points, const Eigen::Vector3f& origin, const DescriptorShape& s);

/// Per ring, the mean over its occupied bins (rotation-invariant; 0 for an empty ring).
std::vector<float> ring_key(const std::vector<float>& d, const DescriptorShape& s);

/// The Euclidean norm of column (sector) `j` of `d`.
float column_norm(const std::vector<float>& d, int j, const DescriptorShape& s);

/// Mean cosine distance between the query's `occupied` columns and the columns of `map` (a
/// descriptor of the same shape) `shift` sectors on; an empty map column is at distance 1.
double shift_distance(const std::vector<float>& query, const std::vector<int>& occupied, const float* map, int shift,
                      const DescriptorShape& s);

}  // namespace tether::global::scan_context
