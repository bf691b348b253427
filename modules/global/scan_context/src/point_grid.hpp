// Points bucketed in cubic cells, for scan_context's refinement and overlap: the nearest map
// point within one cell edge of a query.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

namespace tether::global::scan_context {

using Points = std::vector<Eigen::Vector3f>;

/// Points bucketed in cubic cells, for nearest-point queries up to one cell edge away.
class PointGrid {
 public:
  void build(const Points& points, double cell) {
    inv_ = 1.0 / cell;
    cell_ = static_cast<float>(cell);
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;
    keyed.reserve(points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
      keyed.emplace_back(key_of(cell_index(points[i])), static_cast<std::uint32_t>(i));
    std::sort(keyed.begin(), keyed.end());
    points_.clear();
    cells_.clear();
    points_.reserve(keyed.size());
    for (std::size_t b = 0; b < keyed.size();) {
      std::size_t e = b;
      for (; e < keyed.size() && keyed[e].first == keyed[b].first; ++e) points_.push_back(points[keyed[e].second]);
      cells_.emplace(keyed[b].first, std::make_pair(static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(e)));
      b = e;
    }
  }

  /// The nearest point within `max_distance` (at most one cell edge) of `q`; false when none.
  bool nearest(const Eigen::Vector3f& q, float max_distance, Eigen::Vector3f& found) const {
    const std::array<std::int64_t, 3> c = cell_index(q);
    float best = max_distance * max_distance;
    bool any = false;
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(key_of({c[0] + dx, c[1] + dy, c[2] + dz}));
          if (it == cells_.end()) continue;
          for (std::uint32_t i = it->second.first; i < it->second.second; ++i) {
            const float d2 = (points_[i] - q).squaredNorm();
            if (d2 <= best) {
              best = d2;
              found = points_[i];
              any = true;
            }
          }
        }
      }
    }
    return any;
  }

  float cell() const { return cell_; }

 private:
  std::array<std::int64_t, 3> cell_index(const Eigen::Vector3f& p) const {
    return {static_cast<std::int64_t>(std::floor(p.x() * inv_)), static_cast<std::int64_t>(std::floor(p.y() * inv_)),
            static_cast<std::int64_t>(std::floor(p.z() * inv_))};
  }
  static std::uint64_t key_of(const std::array<std::int64_t, 3>& c) {
    std::uint64_t key = 0;
    for (int a = 0; a < 3; ++a) {
      key = (key << 21) |
            static_cast<std::uint64_t>(std::clamp<std::int64_t>(c[static_cast<std::size_t>(a)] + (1 << 20), 0, (1 << 21) - 1));
    }
    return key;
  }

  double inv_ = 1.0;
  float cell_ = 1.0f;
  Points points_;
  std::unordered_map<std::uint64_t, std::pair<std::uint32_t, std::uint32_t>> cells_;
};

}  // namespace tether::global::scan_context
