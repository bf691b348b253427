// Simulated test data for the global localizers: a scenario's prior map and, at a few places of
// its route, a scan rotated into the gravity frame at the IMU position with the true roll and
// pitch (what core hands a global localizer after gravity estimation), plus the true pose.
#pragma once

#include "scenario.hpp"
#include "simulator.hpp"

#include <tether/config.hpp>
#include <tether/global_localizer.hpp>
#include <tether/types.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace tether::test {

struct Place {
  std::size_t scan_index = 0;
  Isometry3 T_world_imu = Isometry3::Identity();  ///< ground truth
  PointCloud scan;                                ///< gravity-aligned at the IMU position: T_world_imu = Tz(yaw) * [R_rp, t]
};

struct SimScenario {
  std::unique_ptr<sim::Simulator> sim;
  PointCloud map;
};

inline double yaw_of(const Isometry3& T) {
  const Vector3 x = T.linear().col(0);
  return std::atan2(x.y(), x.x());
}

/// The scenario `name` from config/scenarios (map made once per process), with `overrides`
/// ("key.path=value") applied.
inline SimScenario& sim_scenario(const std::string& name, const std::vector<std::string>& overrides = {}) {
  static std::map<std::string, SimScenario> made;
  std::string key = name;
  for (const std::string& o : overrides) key += "|" + o;
  auto it = made.find(key);
  if (it != made.end()) return it->second;
  Config node = Config::load_file(std::string(TETHER_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml");
  for (const std::string& o : overrides) {
    const std::size_t eq = o.find('=');
    node.set(o.substr(0, eq), o.substr(eq + 1));
  }
  const sim::Scenario scenario = sim::parse_scenario(node);
  auto sim = sim::Simulator::create(scenario, 2);
  EXPECT_TRUE(sim.is_ok()) << sim.status().to_string();
  SimScenario s;
  s.sim = std::move(sim.value());
  s.map = s.sim->make_map();
  return made.emplace(key, std::move(s)).first->second;
}

/// Scan `k` as core would give it: lidar points deskewed and moved to the IMU frame, then rotated by the true
/// roll and pitch (the yaw stays unknown). `frames` > 1 accumulates the frames k, k - stride, ...
/// into the gravity frame of frame k with the true motion (a short local map, as odometry gives).
inline Place make_place(const sim::Simulator& sim, std::size_t k, int frames = 1, int stride = 1) {
  Place place;
  place.scan_index = k;
  place.T_world_imu = sim.reference(k).T_world_imu;
  const double yaw = yaw_of(place.T_world_imu);
  // T_gravity_world: undo the translation and the yaw only.
  Isometry3 T_world_gravity = Isometry3::Identity();
  T_world_gravity.linear() = Eigen::AngleAxisd(yaw, Vector3::UnitZ()).toRotationMatrix();
  T_world_gravity.translation() = place.T_world_imu.translation();
  const Isometry3 T_gravity_world = T_world_gravity.inverse();
  const Isometry3& T_imu_lidar = sim.scenario().T_imu_lidar;
  for (int f = 0; f < frames; ++f) {
    if (k < static_cast<std::size_t>(f * stride)) break;
    const std::size_t j = k - static_cast<std::size_t>(f * stride);
    PointCloud lidar;
    sim.make_scan(j, lidar);
    // Deskewed with the true motion at each point's time (core deskews with the IMU).
    const double t_frame = static_cast<double>(sim.scan_offset_ns(j)) * 1e-9;
    float cached = -1.0f;
    Isometry3 T = Isometry3::Identity();
    for (std::size_t i = 0; i < lidar.size(); ++i) {
      const float dt = lidar.has_times() ? lidar.times[i] : 0.0f;
      if (dt != cached) {
        cached = dt;
        T = T_gravity_world * sim.trajectory().pose(t_frame + dt) * T_imu_lidar;
      }
      place.scan.points.push_back((T * lidar.points[i].cast<double>()).cast<float>());
    }
  }
  return place;
}

/// Position and yaw error of a hypothesis.
struct PoseError {
  double xy = 0.0;   ///< [m]
  double z = 0.0;    ///< [m]
  double yaw = 0.0;  ///< [rad]
};

inline PoseError pose_error(const Isometry3& estimate, const Isometry3& truth) {
  PoseError e;
  const Vector3 d = estimate.translation() - truth.translation();
  e.xy = d.head<2>().norm();
  e.z = std::abs(d.z());
  e.yaw = std::abs(std::remainder(yaw_of(estimate) - yaw_of(truth), 2.0 * M_PI));
  return e;
}

/// `count` scan indices spread over the route where the sensor is on the map and sees something.
inline std::vector<std::size_t> spread_places(const sim::Simulator& sim, std::size_t count, std::size_t first = 10) {
  std::vector<std::size_t> candidates;
  for (std::size_t k = first; k < sim.num_scans(); k += 5) {
    const Vector3 t = sim.reference(k).T_world_imu.translation();
    if (sim.mapped(t.x(), t.y())) candidates.push_back(k);
  }
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < count && !candidates.empty(); ++i) {
    out.push_back(candidates[(2 * i + 1) * candidates.size() / (2 * count)]);
  }
  return out;
}

}  // namespace tether::test
