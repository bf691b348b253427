#include "sensor.hpp"

#include <cmath>

namespace tether::sim {

namespace {
constexpr double kDeg = M_PI / 180.0;
}

bool make_sensor_settings(const std::string& model, SensorSettings& s) {
  s = SensorSettings{};
  s.model = model;
  if (model == "kinect") {
    // Azure Kinect NFOV depth (75 x 65 deg, 0.5-5.5 m), subsampled to 128 x 112 for speed.
    s.rate = 10.0;
    s.min_range = 0.5;
    s.max_range = 5.5;
    s.range_noise = 0.003;
    s.range_noise_per_m = 0.002;
    s.dropout = 0.02;
    s.columns = 128;
    s.rows = 112;
    s.h_fov_deg = 75.0;
    s.v_min_deg = -32.5;
    s.v_max_deg = 32.5;
    s.intensity = false;
    s.global_shutter = true;
  } else if (model == "mid360") {
    // Livox MID-360: 200k points/s, 360 x (-7..52) deg, 0.1-40 m.
    s.rate = 10.0;
    s.min_range = 0.1;
    s.max_range = 40.0;
    s.range_noise = 0.02;
    s.dropout = 0.01;
    s.points_per_frame = 20000;
    s.rows = 4;
    s.v_min_deg = -7.0;
    s.v_max_deg = 52.0;
  } else if (model == "vlp16") {
    s.rate = 10.0;
    s.min_range = 0.5;
    s.max_range = 100.0;
    s.range_noise = 0.03;
    s.dropout = 0.01;
    s.columns = 1800;
    s.rows = 16;
    s.v_min_deg = -15.0;
    s.v_max_deg = 15.0;
    s.rings = true;
  } else if (model == "os128") {
    s.rate = 10.0;
    s.min_range = 0.3;
    s.max_range = 120.0;
    s.range_noise = 0.03;
    s.dropout = 0.01;
    s.columns = 1024;
    s.rows = 128;
    s.v_min_deg = -22.5;
    s.v_max_deg = 22.5;
    s.rings = true;
  } else {
    return false;
  }
  return true;
}

void SensorModel::pattern(std::uint64_t frame, RayPattern& out) const {
  const SensorSettings& s = settings_;
  out.dirs.clear();
  out.times.clear();
  out.rings.clear();
  const double period = 1.0 / s.rate;
  if (s.model == "kinect") {
    // Depth camera, optical frame: z forward, x right, y down; rays through a regular pixel grid.
    const double tx = std::tan(0.5 * s.h_fov_deg * kDeg);
    const double ty0 = std::tan(-s.v_max_deg * kDeg), ty1 = std::tan(-s.v_min_deg * kDeg);
    for (int r = 0; r < s.rows; ++r) {
      for (int c = 0; c < s.columns; ++c) {
        const double x = -tx + 2.0 * tx * (c + 0.5) / s.columns;
        const double y = ty0 + (ty1 - ty0) * (r + 0.5) / s.rows;
        out.dirs.push_back(Eigen::Vector3d(x, y, 1.0).normalized().cast<float>());
        out.times.push_back(0.0f);
        out.rings.push_back(static_cast<std::uint16_t>(r));
      }
    }
  } else if (s.model == "mid360") {
    // Livox-like non-repetitive scanning: `rows` heads each sweep a zigzag in elevation while
    // turning once per frame in azimuth; the zigzag frequency is incommensurate with the frame
    // rate, so successive frames fill the gaps of earlier ones.
    const int heads = std::max(1, s.rows);
    const int firings = std::max(1, s.points_per_frame / heads);
    const double zig_per_frame = 67.0 + (std::sqrt(5.0) - 1.0) / 2.0;  // irrational: never repeats
    for (int n = 0; n < firings; ++n) {
      const double t = period * n / firings;
      const double u = static_cast<double>(frame) + static_cast<double>(n) / firings;  // frames since start
      for (int h = 0; h < heads; ++h) {
        const double az = 2.0 * M_PI * (u + static_cast<double>(h) / heads) + 0.37 * std::sin(2.0 * M_PI * 3.0 * u);
        double phase = zig_per_frame * u + 0.5 * h / heads + 0.131 * h;
        phase -= std::floor(phase);
        const double tri = phase < 0.5 ? 2.0 * phase : 2.0 - 2.0 * phase;
        // Uniform in sin(elevation): equal density per solid angle, as the MID-360 roughly has.
        const double s0 = std::sin(s.v_min_deg * kDeg), s1 = std::sin(s.v_max_deg * kDeg);
        const double sin_el = s0 + (s1 - s0) * tri;
        const double cos_el = std::sqrt(std::max(0.0, 1.0 - sin_el * sin_el));
        out.dirs.emplace_back(static_cast<float>(cos_el * std::cos(az)), static_cast<float>(cos_el * std::sin(az)),
                              static_cast<float>(sin_el));
        out.times.push_back(static_cast<float>(t));
        out.rings.push_back(static_cast<std::uint16_t>(h));
      }
    }
  } else {
    // Spinning multi-beam lidar: x forward, z up, turning clockwise seen from above; one column of
    // beams fires at a time.
    for (int c = 0; c < s.columns; ++c) {
      const double t = period * c / s.columns;
      const double az = -2.0 * M_PI * c / s.columns;
      for (int r = 0; r < s.rows; ++r) {
        const double el = (s.v_min_deg + (s.v_max_deg - s.v_min_deg) * r / std::max(1, s.rows - 1)) * kDeg;
        out.dirs.emplace_back(static_cast<float>(std::cos(el) * std::cos(az)), static_cast<float>(std::cos(el) * std::sin(az)),
                              static_cast<float>(std::sin(el)));
        out.times.push_back(static_cast<float>(t));
        out.rings.push_back(static_cast<std::uint16_t>(r));
      }
    }
  }
}

}  // namespace tether::sim
