// The local ground height of a gravity-aligned cloud, so that a height slice follows uneven
// ground (the campus undulates by about +-1 m) the same way in the map and in a scan.
//
// Ground at a cell = the lowest point within `window` cells of it (a min filter over per-cell
// minima): walls, trunks and cars raise a cell's own minimum, but some ground is seen within a few
// metres of almost any object. A scan misses the ground close to the sensor (a MID-360 sees the
// ground only beyond ~10 m), where the lowest points are the feet of nearby walls; for scans a
// robust plane is fitted to the low cells as well, and cells whose min-filtered height lies well
// above that plane use the plane instead.
#pragma once

#include <Eigen/Core>
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace tether::global {

class GroundField {
 public:
  struct Settings {
    double cell = 1.0;             ///< [m] cell edge
    int window = 4;                ///< cells: the min filter reaches this far on each side
    bool plane_fallback = false;   ///< scans: fit a plane and use it where the data look like no ground
    double plane_tolerance = 0.8;  ///< [m] heights this far above the plane are not ground (generous: a ground
                                   ///< estimated too high only drops points, one too low lets ground in)
    double step = 0.4;             ///< [m] a cell whose lowest point is this far above its neighbourhood's has no ground
  };

  GroundField() = default;

  /// Estimates the ground of `points` (gravity-aligned, z up). Empty input gives an empty field.
  static GroundField estimate(const std::vector<Eigen::Vector3f>& points, const Settings& s) {
    GroundField g;
    g.cell_ = s.cell;
    if (points.empty()) return g;
    float min_x = std::numeric_limits<float>::max(), min_y = min_x;
    float max_x = std::numeric_limits<float>::lowest(), max_y = max_x;
    for (const Eigen::Vector3f& p : points) {
      min_x = std::min(min_x, p.x());
      min_y = std::min(min_y, p.y());
      max_x = std::max(max_x, p.x());
      max_y = std::max(max_y, p.y());
    }
    g.x0_ = static_cast<int>(std::floor(min_x / s.cell));
    g.y0_ = static_cast<int>(std::floor(min_y / s.cell));
    g.nx_ = static_cast<int>(std::floor(max_x / s.cell)) - g.x0_ + 1;
    g.ny_ = static_cast<int>(std::floor(max_y / s.cell)) - g.y0_ + 1;
    constexpr float kInf = std::numeric_limits<float>::infinity();
    std::vector<float> cell_min(static_cast<std::size_t>(g.nx_) * g.ny_, kInf);
    for (const Eigen::Vector3f& p : points) {
      float& m = cell_min[g.index(p.x(), p.y())];
      m = std::min(m, p.z());
    }
    // Separable min filter (x, then y).
    std::vector<float> tmp(cell_min.size(), kInf);
    g.z_.assign(cell_min.size(), kInf);
    const int w = s.window;
    for (int y = 0; y < g.ny_; ++y) {
      for (int x = 0; x < g.nx_; ++x) {
        float m = kInf;
        for (int k = std::max(0, x - w); k <= std::min(g.nx_ - 1, x + w); ++k) m = std::min(m, cell_min[g.at(k, y)]);
        tmp[g.at(x, y)] = m;
      }
    }
    for (int y = 0; y < g.ny_; ++y) {
      for (int x = 0; x < g.nx_; ++x) {
        float m = kInf;
        for (int k = std::max(0, y - w); k <= std::min(g.ny_ - 1, y + w); ++k) m = std::min(m, tmp[g.at(x, k)]);
        g.z_[g.at(x, y)] = m;
      }
    }
    // A cell's own lowest point is its ground unless it stands well above the neighbourhood's
    // (a cell of wall, trunk or car only): the min filter alone would sink sloped ground.
    for (std::size_t i = 0; i < cell_min.size(); ++i) {
      if (std::isfinite(cell_min[i]) && cell_min[i] - g.z_[i] < s.step) g.z_[i] = cell_min[i];
    }
    if (s.plane_fallback) g.apply_plane(cell_min, s.plane_tolerance);
    return g;
  }

  bool empty() const { return z_.empty(); }

  /// The fitted plane's height at (x, y), if there is one (scans).
  bool plane_height(float x, float y, float& z) const {
    if (!has_plane_) return false;
    z = static_cast<float>(plane_(0) + plane_(1) * x + plane_(2) * y);
    return true;
  }

  /// Raw bytes for a cache; deserialize() reads them back (false on malformed input).
  std::string serialize() const {
    std::string out;
    const double header_d[4] = {cell_, plane_(0), plane_(1), plane_(2)};
    const std::int32_t header_i[5] = {x0_, y0_, nx_, ny_, has_plane_ ? 1 : 0};
    out.append(reinterpret_cast<const char*>(header_d), sizeof(header_d));
    out.append(reinterpret_cast<const char*>(header_i), sizeof(header_i));
    out.append(reinterpret_cast<const char*>(z_.data()), z_.size() * sizeof(float));
    return out;
  }
  bool deserialize(const std::string& in) {
    double header_d[4];
    std::int32_t header_i[5];
    if (in.size() < sizeof(header_d) + sizeof(header_i)) return false;
    std::memcpy(header_d, in.data(), sizeof(header_d));
    std::memcpy(header_i, in.data() + sizeof(header_d), sizeof(header_i));
    if (!(header_d[0] > 0.0) || header_i[2] < 0 || header_i[3] < 0) return false;
    const std::size_t n = static_cast<std::size_t>(header_i[2]) * static_cast<std::size_t>(header_i[3]);
    if (in.size() != sizeof(header_d) + sizeof(header_i) + n * sizeof(float)) return false;
    cell_ = header_d[0];
    plane_ = Eigen::Vector3d(header_d[1], header_d[2], header_d[3]);
    x0_ = header_i[0];
    y0_ = header_i[1];
    nx_ = header_i[2];
    ny_ = header_i[3];
    has_plane_ = header_i[4] != 0;
    z_.resize(n);
    std::memcpy(z_.data(), in.data() + sizeof(header_d) + sizeof(header_i), n * sizeof(float));
    return true;
  }

  /// Ground height under (x, y) [m]: outside the cloud's extent the plane (scans) or the nearest
  /// cell; +inf where the field knows nothing.
  float height(float x, float y) const {
    if (z_.empty()) return std::numeric_limits<float>::infinity();
    const int ix = static_cast<int>(std::floor(x / cell_)) - x0_;
    const int iy = static_cast<int>(std::floor(y / cell_)) - y0_;
    if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) {
      if (has_plane_) return static_cast<float>(plane_(0) + plane_(1) * x + plane_(2) * y);
      return z_[at(std::clamp(ix, 0, nx_ - 1), std::clamp(iy, 0, ny_ - 1))];  // the nearest cell
    }
    return z_[at(ix, iy)];
  }

 private:
  std::size_t at(int ix, int iy) const { return static_cast<std::size_t>(iy) * nx_ + ix; }
  std::size_t index(float x, float y) const {
    const int ix = std::clamp(static_cast<int>(std::floor(x / cell_)) - x0_, 0, nx_ - 1);
    const int iy = std::clamp(static_cast<int>(std::floor(y / cell_)) - y0_, 0, ny_ - 1);
    return at(ix, iy);
  }

  /// z = a + b x + c y through the low cells: start from the lowest third of the cell minima,
  /// then refit on every cell within the tolerance of the previous plane.
  void apply_plane(const std::vector<float>& cell_min, double tolerance) {
    struct Sample {
      double x, y, z;
    };
    std::vector<Sample> cells;
    for (int y = 0; y < ny_; ++y) {
      for (int x = 0; x < nx_; ++x) {
        const float m = cell_min[at(x, y)];
        if (std::isfinite(m)) cells.push_back({(x0_ + x + 0.5) * cell_, (y0_ + y + 0.5) * cell_, m});
      }
    }
    if (cells.size() < 8) return;
    std::vector<double> zs;
    for (const Sample& c : cells) zs.push_back(c.z);
    std::nth_element(zs.begin(), zs.begin() + static_cast<std::ptrdiff_t>(zs.size() / 3), zs.end());
    const double third = zs[zs.size() / 3];
    Eigen::Vector3d plane(third, 0.0, 0.0);
    bool first = true;
    for (int iteration = 0; iteration < 6; ++iteration) {
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      std::size_t used = 0;
      for (const Sample& c : cells) {
        const double r = c.z - (plane(0) + plane(1) * c.x + plane(2) * c.y);
        if (first ? c.z > third : std::abs(r) > tolerance) continue;
        const Eigen::Vector3d row(1.0, c.x, c.y);
        A += row * row.transpose();
        b += row * c.z;
        ++used;
      }
      first = false;
      if (used < 8) return;
      A.diagonal() += Eigen::Vector3d(1e-9, 1e-6, 1e-6);
      plane = A.ldlt().solve(b);
    }
    // A ground that tilts more than ~30 deg is not a ground.
    if (!plane.allFinite() || std::hypot(plane(1), plane(2)) > 0.6) return;
    plane_ = plane;
    has_plane_ = true;
    for (int y = 0; y < ny_; ++y) {
      for (int x = 0; x < nx_; ++x) {
        const double px = (x0_ + x + 0.5) * cell_, py = (y0_ + y + 0.5) * cell_;
        const double ground = plane(0) + plane(1) * px + plane(2) * py;
        float& z = z_[at(x, y)];
        if (!std::isfinite(z) || z > ground + tolerance) z = static_cast<float>(ground);
      }
    }
  }

  double cell_ = 1.0;
  int x0_ = 0, y0_ = 0, nx_ = 0, ny_ = 0;
  std::vector<float> z_;
  Eigen::Vector3d plane_ = Eigen::Vector3d::Zero();
  bool has_plane_ = false;
};

}  // namespace tether::global
