#include <tether/estimator/map_footprint.hpp>

#include <cmath>

namespace tether {

std::uint64_t MapFootprint::key(std::int64_t i, std::int64_t j) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 32) | static_cast<std::uint32_t>(j);
}

MapFootprint MapFootprint::build(const PointCloud& map, double cell) {
  MapFootprint out;
  out.cell_ = cell > 0.0 ? cell : 1.0;
  std::unordered_set<std::uint64_t> occupied;
  occupied.reserve(map.size() / 16 + 1);
  for (const Eigen::Vector3f& p : map.points) {
    if (!p.allFinite()) continue;
    occupied.insert(key(static_cast<std::int64_t>(std::floor(p.x() / out.cell_)),
                        static_cast<std::int64_t>(std::floor(p.y() / out.cell_))));
  }
  out.cells_.reserve(occupied.size());
  for (const std::uint64_t k : occupied) {
    const std::int64_t i = static_cast<std::int32_t>(k >> 32), j = static_cast<std::int32_t>(k & 0xffffffffu);
    bool interior = true;
    for (int di = -1; di <= 1 && interior; ++di)
      for (int dj = -1; dj <= 1 && interior; ++dj) interior = occupied.count(key(i + di, j + dj)) > 0;
    if (interior) out.cells_.insert(k);
  }
  return out;
}

bool MapFootprint::contains(double x, double y) const {
  if (!std::isfinite(x) || !std::isfinite(y)) return false;
  return cells_.count(key(static_cast<std::int64_t>(std::floor(x / cell_)), static_cast<std::int64_t>(std::floor(y / cell_)))) > 0;
}

}  // namespace tether
