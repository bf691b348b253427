// Range sensor models: the rays a sensor fires in one frame, each with its own firing time, in
// the sensor (lidar) frame. Ray casting, noise and motion happen in the simulator.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace tether::sim {

/// Everything that defines a sensor. Defaults are per model (see make_sensor_settings).
struct SensorSettings {
  std::string model = "mid360";    ///< kinect | mid360 | vlp16 | os128
  double rate = 10.0;              ///< frames per second [Hz]
  double min_range = 0.1;          ///< [m] closer surfaces give no return
  double max_range = 40.0;         ///< [m]
  double range_noise = 0.02;       ///< [m] standard deviation along the ray
  double range_noise_per_m = 0.0;  ///< [m/m] extra standard deviation per metre of range
  double dropout = 0.01;           ///< probability that a return is lost
  int columns = 0;                 ///< kinect: image width; spinning: columns per revolution
  int rows = 0;                    ///< kinect: image height; spinning: number of beams
  double h_fov_deg = 360.0;        ///< [deg] kinect: full horizontal field of view
  double v_min_deg = -7.0;         ///< [deg] lowest elevation (kinect: -v_fov / 2)
  double v_max_deg = 52.0;         ///< [deg] highest elevation
  int points_per_frame = 20000;    ///< mid360: firings per frame
  bool intensity = true;           ///< emit an intensity channel
  bool rings = false;              ///< emit the beam index
  bool global_shutter = false;     ///< all points of a frame share the frame stamp (depth cameras)
};

/// Defaults of a model; false when the model is unknown.
bool make_sensor_settings(const std::string& model, SensorSettings& out);

/// The ray pattern of frame `frame`: unit directions in the lidar frame, times relative to the
/// frame stamp in [0, 1 / rate), nondecreasing, and the beam of each ray.
struct RayPattern {
  std::vector<Eigen::Vector3f> dirs;
  std::vector<float> times;
  std::vector<std::uint16_t> rings;
};

class SensorModel {
 public:
  explicit SensorModel(SensorSettings settings) : settings_(std::move(settings)) {}
  const SensorSettings& settings() const { return settings_; }
  double period() const { return 1.0 / settings_.rate; }
  /// Fills `out` with the rays of frame `frame` (non-repetitive patterns change from frame to frame).
  void pattern(std::uint64_t frame, RayPattern& out) const;

 private:
  SensorSettings settings_;
};

}  // namespace tether::sim
