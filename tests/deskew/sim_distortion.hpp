// Motion distortion in the simulator: the median distance of scan points to the world's true
// surfaces, raw and deskewed, over the frames of a time interval of a scenario.
//
// Distance of a point: the point is put in the world with the true pose at the frame's (new)
// stamp; a ray from the IMU origin at that time through the point meets the true surface at h
// with normal n; the distance is |n . (p - h)|, the distance to the surface's tangent plane
// where the line of sight meets it. For a point near a surface that is its distance to it; a
// smeared point is measured against whatever surface lies behind or in front of it.
#pragma once

#include "deskew_fixture.hpp"
#include "scenario.hpp"
#include "simulator.hpp"

#include <tether/config.hpp>
#include <tether/engine/estimator/imu_motion.hpp>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace tether::test {

/// Median distances [m] over the points of the measured frames.
struct DistortionFigures {
  double raw = 0.0;    ///< no deskewing, frame at its stamp (the sweep's start)
  double imu = 0.0;    ///< deskewed with ImuMotionPrediction (state from the previous frame)
  double gyro = 0.0;   ///< deskewed with the gyro alone (rotation only)
  double truth = 0.0;  ///< deskewed with the true trajectory: the sensor-noise floor
  std::size_t frames = 0, points = 0;
};

class SimDistortion {
 public:
  /// Loads `scenario_file` and builds its simulator and all IMU samples up to `until` [s since the scenario start].
  SimDistortion(const std::string& scenario_file, double until) {
    scenario_ = sim::parse_scenario(Config::load_file(scenario_file));
    auto created = sim::Simulator::create(scenario_, 2);
    if (!created) {
      status_ = created.status();
      return;
    }
    sim_ = std::move(created.value());
    sim::ImuGenerator generator(sim_->scenario(), sim_->trajectory());
    for (std::size_t j = 0; j < sim_->num_imu(); ++j) {
      const std::int64_t offset = sim_->imu_offset_ns(j);
      if (static_cast<double>(offset) * 1e-9 > until) break;
      imu_.push_back(generator.next(static_cast<double>(offset) * 1e-9, sim_->stamp(offset)));
    }
  }
  const Status& status() const { return status_; }
  const sim::Scenario& scenario() const { return scenario_; }

  /// True T_world_imu at an absolute stamp.
  Isometry3 pose(double stamp) const { return sim_->trajectory().pose(stamp - scenario_.start_stamp); }

  /// Every `stride`-th frame whose sweep starts in [begin, end] (s since the scenario start).
  DistortionFigures measure(double begin, double end, std::size_t stride, Preprocessor& deskew, Preprocessor& gyro_deskew) const {
    std::vector<double> raw, imu, gyro, truth;
    DistortionFigures f;
    const double period = sim_->sensor().period();
    const ExactMotion exact([this](double t) { return pose(t); }, -1e18, 1e18);
    ImuBias bias;  // the estimate a converged estimator would hold: the scenario's initial biases
    bias.acc = scenario_.imu.acc_bias;
    bias.gyro = scenario_.imu.gyro_bias;
    std::size_t seen = 0;
    for (std::size_t k = 1; k < sim_->num_scans(); ++k) {
      const double t_frame = static_cast<double>(sim_->scan_offset_ns(k)) * 1e-9;
      if (t_frame < begin) continue;
      if (t_frame > end) break;
      if (seen++ % stride != 0) continue;
      PointCloud cloud;
      sim_->make_scan(k, cloud);
      if (cloud.empty()) continue;
      for (Eigen::Vector3f& p : cloud.points) p = (scenario_.T_imu_lidar * p.cast<double>()).cast<float>();
      const double stamp = cloud.stamp;
      // The state estimate at the previous frame, as the estimator would hand it over.
      const double state_stamp = stamp - period;
      const sim::Kinematics kin = sim_->trajectory().kinematics(state_stamp - scenario_.start_stamp);
      NavState state;
      state.T_world_imu.linear() = kin.q_world_imu.toRotationMatrix();
      state.T_world_imu.translation() = kin.p_world;
      state.v_world = kin.v_world;
      ImuMotionPrediction full, rotation;
      if (!full.reset(imu_, state_stamp, state, bias, stamp, stamp + period) ||
          !rotation.reset_gyro_only(imu_, bias.gyro, stamp, stamp + period)) {
        continue;
      }
      distances(cloud, raw);
      distances(deskewed(deskew, cloud, &full), imu);
      distances(deskewed(gyro_deskew, cloud, &rotation), gyro);
      distances(deskewed(deskew, cloud, &exact), truth);
      ++f.frames;
    }
    f.points = raw.size();
    f.raw = median(raw);
    f.imu = median(imu);
    f.gyro = median(gyro);
    f.truth = median(truth);
    return f;
  }

 private:
  static PointCloud deskewed(Preprocessor& deskew, PointCloud cloud, const MotionPrediction* motion) {
    PreprocessContext context;
    context.motion = motion;
    if (!deskew.process(cloud, context)) cloud.clear();
    return cloud;
  }

  void distances(const PointCloud& cloud, std::vector<double>& out) const {
    const Isometry3 T_world_imu = pose(cloud.stamp);
    const Vector3 o = T_world_imu.translation();
    for (const Eigen::Vector3f& p : cloud.points) {
      const Vector3 p_world = T_world_imu * p.cast<double>();
      const double range = (p_world - o).norm();
      if (range < 1e-3) continue;
      const Vector3 d = (p_world - o) / range;
      sim::Hit hit;
      if (!sim_->world().cast(o, d, range + 5.0, hit)) continue;
      out.push_back(std::abs(hit.normal.dot(p_world - (o + hit.range * d))));
    }
  }

  static double median(std::vector<double>& v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  }

  Status status_;
  sim::Scenario scenario_;
  std::unique_ptr<sim::Simulator> sim_;
  std::vector<ImuSample> imu_;
};

}  // namespace tether::test
