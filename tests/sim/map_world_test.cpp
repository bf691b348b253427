// map:PATH worlds: a point cloud ray-cast through an OctoMap behaves like the surfaces it samples.
#include "test_util.hpp"

#include <tether/io.hpp>

#include <algorithm>
#include <cmath>

namespace tether::sim {
namespace {

TEST(SimMapWorld, OctoMapOfASampledWorldCastsLikeTheWorld) {
  // Sample the indoor floor densely, write it as a PCD and use that file as a world.
  const std::unique_ptr<AnalyticWorld> indoor = make_indoor_world();
  std::vector<SurfacePoint> samples;
  indoor->sample_surfaces(0.05, 1, {}, samples);
  PointCloud cloud;
  for (const SurfacePoint& s : samples)
    if (s.p.x() < 23.0f && s.p.y() < 11.0f) cloud.points.push_back(s.p);  // the hall and its walls
  const std::filesystem::path dir = testing::fresh_dir("map_world");
  ASSERT_TRUE(write_pcd((dir / "hall.pcd").string(), cloud).is_ok());

  auto sim = testing::simulator_from(R"(
name: map_world
world: { type: "map:)" + (dir / "hall.pcd").string() +
                                     R"(", resolution: 0.1, ground_z: 0.0 }
sensor: { type: vlp16, dropout: 0, range_noise: 0 }
trajectory: { start: [12.5, 6.2, 0], sway: 0 }
map: { spacing: 0.2 }
duration: 1
)");
  ASSERT_TRUE(sim);
  EXPECT_NE(sim->world().describe().find("octomap"), std::string::npos);
  EXPECT_DOUBLE_EQ(sim->world().ground_height(3.0, 4.0), 0.0);

  // The same rays against the analytic hall: ranges agree to about a voxel.
  const Isometry3 T = sim->trajectory().pose(0.0) * sim->scenario().T_imu_lidar;
  std::vector<double> errors;
  RayPattern pattern;
  sim->sensor().pattern(0, pattern);
  for (std::size_t i = 0; i < pattern.dirs.size(); i += 13) {
    const Vector3 d = T.linear() * pattern.dirs[i].cast<double>();
    Hit a, b;
    const bool hit_map = sim->world().cast(T.translation(), d, 30.0, a);
    const bool hit_world = indoor->cast(T.translation(), d, 30.0, b);
    if (!hit_world) continue;
    const Vector3 p = T.translation() + b.range * d;
    if (p.x() > 22.5 || p.y() > 10.5) continue;  // through a door, beyond the sampled part
    // Voxels are 0.1 m thick: at grazing incidence their faces are metres from the true surface.
    if (std::abs(b.normal.dot(d)) < 0.3) continue;
    ASSERT_TRUE(hit_map) << i;
    errors.push_back(std::abs(a.range - b.range));
  }
  ASSERT_GT(errors.size(), 300u);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.1);
  EXPECT_LT(errors[errors.size() * 9 / 10], 0.25);

  // Its prior map is the cloud, thinned.
  const PointCloud map = sim->make_map();
  EXPECT_GT(map.size(), cloud.size() / 20);
  EXPECT_LT(map.size(), cloud.size());
}

TEST(SimMapWorld, AMissingFileIsAClearError) {
  auto made = Simulator::create(testing::scenario_from(R"(
name: missing
world: "map:/nonexistent/cloud.pcd"
sensor: vlp16
duration: 1
)"),
                                1);
  ASSERT_FALSE(made.is_ok());
  EXPECT_NE(made.status().message().find("/nonexistent/cloud.pcd"), std::string::npos) << made.status().message();
}

}  // namespace
}  // namespace tether::sim
