// A scenario file: which world, which sensor and IMU, the route and its challenges, and how the
// prior map is made. Parsing validates every key and throws ConfigError naming file, line and key
// path on the first problem; the recorded files a scenario may replay (trajectory.file, imu.file)
// are read here too, so that a missing file or a bad line is reported with the key that named it.
//
// Challenges (challenges: [{ type, start, end, ... }], times [s] from the scenario start):
//  - quick_motion { speed, turn_rate }: fast walking with swings;
//  - shaking { rate }: violent shaking at that RMS angular rate;
//  - blackout: the LiDAR returns nothing (frames still arrive, empty); with `imu: false` the whole
//    rig is dark: no scan events and no IMU samples in [start, end) while the route carries the
//    sensor on, which is how a kidnapping is made (label it, e.g. `label: kidnap`);
//  - degeneration { max_range }: a label, and optionally a range limit.
//
// Recorded motion: `trajectory: { file: TUM, offset: [x, y, z], yaw_deg, start, duration, level }`
// replaces the waypoint route by a recorded trajectory of the IMU frame, placed in the world by
// p_world = Rz(yaw) R_level p_file + offset (R_level: identity unless `level`); the scenario's time
// 0 is the file's first stamp plus `start`. `imu: { file: CSV }` replays recorded samples
// (stamp ax ay az gx gy gz, m/s^2 and rad/s, in the IMU frame of that trajectory, on the same
// clock as the TUM stamps) instead of simulating them.
#pragma once

#include "sensor.hpp"
#include "world.hpp"

#include <tether/config.hpp>
#include <tether/types.hpp>

#include <optional>
#include <string>
#include <vector>

namespace tether::sim {

struct WorldSettings {
  std::string type = "indoor";              ///< indoor | campus | map
  std::string path;                         ///< map: the point cloud (PCD/PLY)
  double resolution = 0.1;                  ///< [m] map: OctoMap voxel size
  double ground_z = 0.0;                    ///< [m] map: height of the walkable ground
  std::uint64_t layout_seed = 7;            ///< campus: layout (independent of the scenario seed)
  Rect extent{-30.0, -30.0, 390.0, 230.0};  ///< [m] campus: area with structures (beyond the mapped campus)
  double ground_amplitude = 1.0;            ///< [m] campus: scale of the ground undulation
};

struct ImuSettings {
  double rate = 200.0;                                 ///< [Hz]
  double acc_noise = 0.02;                             ///< accelerometer white noise density [m/s^2/sqrt(Hz)]
  double gyro_noise = 0.002;                           ///< gyro white noise density [rad/s/sqrt(Hz)]
  double acc_bias_rw = 0.0005;                         ///< accelerometer bias random walk [m/s^3/sqrt(Hz)]
  double gyro_bias_rw = 0.00002;                       ///< gyro bias random walk [rad/s^2/sqrt(Hz)]
  Vector3 acc_bias = Vector3(0.03, -0.02, 0.04);       ///< initial accelerometer bias [m/s^2]
  Vector3 gyro_bias = Vector3(0.002, -0.0015, 0.001);  ///< initial gyro bias [rad/s]
  double acc_range = 0.0;                              ///< saturation [m/s^2], 0 = none
  double gyro_range = 0.0;                             ///< saturation [rad/s], 0 = none
  double gravity = 9.80665;                            ///< [m/s^2]
  std::string file;                                    ///< recorded samples to replay instead ("" = simulate)
  std::vector<ImuSample> recorded;                     ///< the file's samples, as read (file clock, IMU frame)
};

struct RegionSpec {
  Rect rect;          ///< [m]
  std::string label;  ///< for the intervals file
};

struct MapSettings {
  double spacing = 0.1;            ///< [m] distance between surface samples
  double noise = 0.01;             ///< [m] isotropic standard deviation
  std::optional<Rect> keep;        ///< only this area is mapped (none = everything)
  std::vector<RegionSpec> remove;  ///< unmapped holes
  int missing_objects = 0;         ///< world objects left out of the map
  int phantom_objects = 0;         ///< boxes in the map that the world does not have
  double defect_radius = 15.0;     ///< [m] defects are placed within this distance of the route
};

struct WaypointSpec {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  ///< [m]
  std::optional<double> height;                  ///< [m] sensor height above ground on arrival
  std::optional<double> speed;                   ///< [m/s] cruise speed towards this waypoint
  std::optional<double> turn_rate;               ///< [rad/s] yaw rate limit towards this waypoint
  std::optional<double> yaw;                     ///< [rad] hold this heading (strafe) instead of facing the way
  std::optional<double> accel;                   ///< [m/s^2] acceleration limit towards this waypoint
  double wait = 0.0;                             ///< [s] stand still on arrival
};

/// A recorded trajectory (TUM, poses of the IMU) that replaces the waypoint route.
struct RecordedTrajectory {
  std::string file;                  ///< TUM file ("" = none: follow the waypoints)
  Vector3 offset = Vector3::Zero();  ///< [m] world position of the file's origin (after the rotations)
  double yaw = 0.0;                  ///< [rad] rotation of the file's frame about the world z
  double start = 0.0;                ///< [s] after the file's first stamp: the scenario's time 0
  double duration = 0.0;             ///< [s] used from there, 0 = to the end of the file
  bool level = false;                ///< rotate the file's frame so that the recorded IMU's gravity is -z
  std::vector<ReferencePose> poses;  ///< the file, as read (file frame and clock)
};

struct TrajectorySettings {
  Eigen::Vector2d start_xy = Eigen::Vector2d::Zero();  ///< [m]
  double start_yaw = 0.0;                              ///< [rad]
  double height = 1.2;                                 ///< [m] sensor height above the ground
  double speed = 0.8;                                  ///< [m/s]
  double turn_rate = 0.8;                              ///< [rad/s]
  double accel = 0.6;                                  ///< [m/s^2] translational acceleration limit
  double yaw_accel = 2.0;                              ///< [rad/s^2]
  double idle_start = 3.0;                             ///< [s] standing still before moving (gravity estimation)
  double idle_end = 2.0;                               ///< [s]
  double knot_dt = 0.02;                               ///< [s] B-spline knot spacing
  double sway = 1.0;                                   ///< scale of the hand-held sway (0 = none)
  std::vector<WaypointSpec> waypoints;
  RecordedTrajectory recorded;  ///< trajectory.file and its placement; excludes the waypoint keys
};

struct ChallengeSpec {
  std::string type;        ///< quick_motion | shaking | blackout | degeneration
  double start = 0.0;      ///< [s] from the scenario start
  double end = 0.0;        ///< [s]
  std::string label;       ///< for the intervals file (default: the type)
  double speed = 1.6;      ///< quick_motion [m/s]
  double turn_rate = 1.1;  ///< quick_motion [rad/s]: also the peak rate of the swings
  double rate = 5.0;       ///< shaking: RMS angular rate [rad/s]
  double max_range = 0.0;  ///< degeneration: range limit while active [m], 0 = label only
  bool imu = true;         ///< blackout: false darkens the IMU too and drops the scan events (kidnapping)
};

struct Scenario {
  std::string name;
  std::string description;
  std::uint64_t seed = 1;
  double start_stamp = 0.0;  ///< [s] stamp of the first event
  double duration = 0.0;     ///< [s] 0 = as long as the route
  WorldSettings world;
  SensorSettings sensor;
  Isometry3 T_imu_lidar = Isometry3::Identity();
  ImuSettings imu;
  bool imu_noise = true;  ///< false: perfect IMU (no noise, no bias)
  MapSettings map;
  TrajectorySettings trajectory;
  std::vector<ChallengeSpec> challenges;
};

/// Parses and validates; throws ConfigError with the key path of the first problem.
Scenario parse_scenario(const Config& root);

}  // namespace tether::sim
