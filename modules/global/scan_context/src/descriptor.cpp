#include "descriptor.hpp"

#include <algorithm>
#include <cmath>

namespace tether::global::scan_context {

std::vector<float> describe(const Points& points, const Eigen::Vector3f& origin, const DescriptorShape& s) {
  std::vector<float> d(s.cells(), 0.0f);
  const float r_max = static_cast<float>(s.max_radius);
  const float max_h = static_cast<float>(s.max_height);
  const float ring_inv = static_cast<float>(s.rings) / r_max;
  const float sector_inv = static_cast<float>(s.sectors) / static_cast<float>(2.0 * M_PI);
  for (const Eigen::Vector3f& q : points) {
    const Eigen::Vector3f p = q - origin;
    const float r = std::hypot(p.x(), p.y());
    if (r >= r_max || p.z() > max_h) continue;
    const float h = std::max(p.z(), 0.0f) + 0.05f;  // the floor too: a bin with points is never 0
    const int ring = std::min(s.rings - 1, static_cast<int>(r * ring_inv));
    const int sec =
        std::clamp(static_cast<int>((std::atan2(p.y(), p.x()) + static_cast<float>(M_PI)) * sector_inv), 0, s.sectors - 1);
    float& v = d[static_cast<std::size_t>(ring) * s.sectors + sec];
    v = std::max(v, h);
  }
  if (s.occlusion) {
    const float tall = static_cast<float>(s.sensor_height) + 0.2f;
    for (int sec = 0; sec < s.sectors; ++sec) {
      bool blocked = false;
      for (int ring = 0; ring < s.rings; ++ring) {
        float& v = d[static_cast<std::size_t>(ring) * s.sectors + sec];
        if (blocked) v = 0.0f;
        blocked = blocked || v > tall;
      }
    }
  }
  return d;
}

std::vector<float> ring_key(const std::vector<float>& d, const DescriptorShape& s) {
  std::vector<float> key(static_cast<std::size_t>(s.rings), 0.0f);
  for (int r = 0; r < s.rings; ++r) {
    float sum = 0.0f;
    int n = 0;
    for (int j = 0; j < s.sectors; ++j) {
      const float v = d[static_cast<std::size_t>(r) * s.sectors + j];
      if (v > 0.0f) {
        sum += v;
        ++n;
      }
    }
    key[static_cast<std::size_t>(r)] = n > 0 ? sum / static_cast<float>(n) : 0.0f;
  }
  return key;
}

float column_norm(const std::vector<float>& d, int j, const DescriptorShape& s) {
  float n = 0.0f;
  for (int r = 0; r < s.rings; ++r) {
    const float v = d[static_cast<std::size_t>(r) * s.sectors + j];
    n += v * v;
  }
  return std::sqrt(n);
}

double shift_distance(const std::vector<float>& query, const std::vector<int>& occupied, const float* map, int shift,
                      const DescriptorShape& s) {
  const int S = s.sectors;
  double sum = 0.0;
  for (int j : occupied) {
    const int k = (j + shift) % S;
    double dot = 0.0, nq = 0.0, nm = 0.0;
    for (int r = 0; r < s.rings; ++r) {
      const double q = query[static_cast<std::size_t>(r) * S + j];
      const double m = map[static_cast<std::size_t>(r) * S + k];
      dot += q * m;
      nq += q * q;
      nm += m * m;
    }
    sum += nm > 0.0 && nq > 0.0 ? 1.0 - dot / std::sqrt(nq * nm) : 1.0;
  }
  return sum / static_cast<double>(occupied.size());
}

}  // namespace tether::global::scan_context
