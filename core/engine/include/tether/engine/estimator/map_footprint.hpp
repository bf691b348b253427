// Where the prior map has been mapped, seen from above: the cells of a 2D grid whose 3x3
// neighbourhood all hold map points. Inside the footprint the sensor should see the map; off the
// map there for long, the estimate is lost rather than in an unmapped stretch (the estimator's
// `lost_after`). The one-cell erosion keeps the edges of the map, and of holes cut into it
// (unmapped rooms), out: a sensor just past an edge is off the map legitimately.
//
// Threading: immutable once built; contains() may be called from any thread.
#pragma once

#include <tether/types.hpp>
#include <tether/voxel_hash.hpp>

namespace tether {

class MapFootprint {
 public:
  MapFootprint() = default;
  /// The footprint of `map` (world frame) on cells of edge `cell` [m] (> 0).
  static MapFootprint build(const PointCloud& map, double cell);

  /// True when (x, y) falls in a footprint cell.
  bool contains(double x, double y) const;
  std::size_t size() const { return cells_.size(); }  ///< footprint cells
  double cell() const { return 1.0 / inv_cell_; }

 private:
  double inv_cell_ = 1.0;
  VoxelIndex cells_;  ///< a set (slots unused) of the shared voxel keys at z = 0
};

}  // namespace tether
