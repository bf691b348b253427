#include <tether/engine/estimator/map_footprint.hpp>

#include <vector>

namespace tether {

namespace {

// The cell of (x, y): a voxel of the shared voxel keys at z = 0.
bool cell_key(double x, double y, double inv_cell, std::uint64_t& key) {
  return voxel_key(Eigen::Vector3d(x, y, 0.0), inv_cell, key);
}

}  // namespace

MapFootprint MapFootprint::build(const PointCloud& map, double cell) {
  MapFootprint out;
  out.inv_cell_ = 1.0 / (cell > 0.0 ? cell : 1.0);
  VoxelIndex occupied;
  std::vector<std::uint64_t> keys;
  for (const Eigen::Vector3f& p : map.points) {
    std::uint64_t key;
    bool inserted = false;
    if (cell_key(p.x(), p.y(), out.inv_cell_, key)) occupied.insert(key, 0, inserted);
    if (inserted) keys.push_back(key);
  }
  for (const std::uint64_t key : keys) {
    bool interior = true;
    for (int o = 0; o < 9 && interior; ++o) {  // the cell and its 8 neighbours
      std::uint64_t neighbour;
      interior = offset_voxel(key, o % 3 - 1, o / 3 - 1, 0, neighbour) && occupied.find(neighbour) >= 0;
    }
    bool inserted = false;
    if (interior) out.cells_.insert(key, 0, inserted);
  }
  return out;
}

bool MapFootprint::contains(double x, double y) const {
  std::uint64_t key;
  return cell_key(x, y, inv_cell_, key) && cells_.find(key) >= 0;
}

}  // namespace tether
