// Inputs for registration tests: the real pairs (small_gicp's in tests/data, KITTI's in the shared
// data folder; downsampled the same way for every backend), simulated scenes, and pose-error helpers.
#pragma once

#include <tether/status.hpp>
#include <tether/types.hpp>

#include "common/test_data.hpp"

#include <random>
#include <string>
#include <vector>

namespace tether::testing {

/// Voxel-grid downsampling: one point (the centroid) per occupied voxel of edge `leaf` [m].
PointCloud downsample(const PointCloud& cloud, double leaf);

/// Two scans to register and the reference T_target_source.
struct RegistrationPair {
  std::string name;   ///< e.g. "small_gicp_pair", "kitti00_1_to_0"
  PointCloud source;  ///< downsampled
  PointCloud target;  ///< downsampled
  Isometry3 T_target_source = Isometry3::Identity();
  double max_rotation_error = 0.0;     ///< [rad] tolerance of the issue for this pair
  double max_translation_error = 0.0;  ///< [m]
};

/// The small_gicp PLY pair (tests/data), downsampled at `leaf`; reference from T_target_source.txt.
Result<RegistrationPair> load_small_gicp_pair(double leaf = 0.25);

/// KITTI 00 frame `source_index` to frame `target_index` (0-5), downsampled at `leaf`, with the
/// ground truth T_velo_target_velo_source = Tr^-1 * P_target^-1 * P_source * Tr.
Result<RegistrationPair> load_kitti_pair(int source_index, int target_index, double leaf = 0.25);

/// KITTI 00 frame `index` downsampled at `leaf`.
Result<PointCloud> load_kitti_frame(int index, double leaf = 0.25);
/// KITTI 00 ground truth pose of frame `index` in the velodyne frame of frame 0.
Result<Isometry3> kitti_T_velo0_velo(int index);

/// A closed rectangular corridor along x: floor, ceiling and two walls, points sampled at random
/// with `noise` [m] Gaussian noise. Same seed, same points.
PointCloud make_corridor(double length, double width, double height, double spacing, double noise, unsigned seed);

/// A solid axis-aligned box [lo, hi] (a wall, a floor slab) [m].
struct Box {
  Eigen::Vector3d lo;
  Eigen::Vector3d hi;
};

/// Two rooms of a building, 3 m high, with 0.3 m outer walls and 0.2 m floor and ceiling slabs,
/// split by a partition wall of `thickness` [m] whose first face is at x = `x0`; the floor is at
/// z = `floor_z`. Every face of every wall and slab is a solid surface.
std::vector<Box> make_partitioned_rooms(double thickness, double x0, double floor_z);

/// Points on every face of every box that is not inside another box (what a map of the
/// building holds: both faces of every wall), `spacing` [m] apart on average, with `noise`.
PointCloud sample_box_surfaces(const std::vector<Box>& boxes, double spacing, double noise, unsigned seed);

/// A spinning LiDAR at T_world_sensor: `beams` rings over +-25 deg elevation, `azimuths` rays a
/// ring, the first box surface each ray hits, with `noise` [m] along the ray, in the sensor frame.
PointCloud ray_cast(const std::vector<Box>& boxes, const Isometry3& T_world_sensor, int beams, int azimuths, double noise,
                    unsigned seed);

/// Rotation angle [rad] and translation norm [m] of T_a^-1 * T_b.
double rotation_error(const Isometry3& T_a, const Isometry3& T_b);
double translation_error(const Isometry3& T_a, const Isometry3& T_b);

/// A random pose with rotation angle uniform in [0, max_angle] about a random axis and
/// translation uniform in [0, max_translation] along a random direction.
Isometry3 random_perturbation(std::mt19937& rng, double max_angle, double max_translation);

}  // namespace tether::testing
