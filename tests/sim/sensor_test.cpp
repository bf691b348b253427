// Sensor models: ray patterns, field of view, range limits, point counts, per-point times and
// motion distortion, blackouts.
#include "test_util.hpp"

#include <cmath>

namespace tether::sim {
namespace {

using testing::simulator_from;

constexpr double kDeg = M_PI / 180.0;

double elevation_deg(const Eigen::Vector3f& p) { return std::atan2(p.z(), std::hypot(p.x(), p.y())) / kDeg; }

TEST(SimSensor, PatternsHaveTheirPointCountsFieldOfViewAndTimes) {
  struct Case {
    const char* model;
    std::size_t rays;
  };
  for (const Case& c : {Case{"kinect", 128 * 112}, Case{"mid360", 20000}, Case{"vlp16", 16 * 1800}, Case{"os128", 128 * 1024}}) {
    SensorSettings s;
    ASSERT_TRUE(make_sensor_settings(c.model, s));
    const SensorModel model(s);
    RayPattern pattern;
    model.pattern(3, pattern);
    EXPECT_EQ(pattern.dirs.size(), c.rays) << c.model;
    ASSERT_EQ(pattern.times.size(), pattern.dirs.size());
    for (std::size_t i = 0; i < pattern.dirs.size(); ++i) {
      const Eigen::Vector3f& d = pattern.dirs[i];
      ASSERT_NEAR(d.norm(), 1.0f, 1e-5f);
      ASSERT_GE(pattern.times[i], 0.0f);
      ASSERT_LT(pattern.times[i], static_cast<float>(model.period()));
      if (i > 0) {
        ASSERT_GE(pattern.times[i], pattern.times[i - 1]) << c.model;
      }
      if (std::string(c.model) == "kinect") {
        // Optical frame: z forward; 75 x 65 deg.
        ASSERT_GT(d.z(), 0.0f);
        ASSERT_LE(std::abs(std::atan2(d.x(), d.z())), 37.5 * kDeg + 1e-6);
        ASSERT_LE(std::abs(std::atan2(d.y(), d.z())), 32.5 * kDeg + 1e-6);
      } else {
        const double el = elevation_deg(d);
        ASSERT_GE(el, s.v_min_deg - 1e-3) << c.model;
        ASSERT_LE(el, s.v_max_deg + 1e-3) << c.model;
      }
    }
  }
  // The MID-360 pattern does not repeat: two frames fire in different directions.
  SensorSettings s;
  make_sensor_settings("mid360", s);
  RayPattern a, b;
  SensorModel(s).pattern(0, a);
  SensorModel(s).pattern(1, b);
  double moved = 0.0;
  for (std::size_t i = 0; i < a.dirs.size(); ++i) moved += (a.dirs[i] - b.dirs[i]).norm();
  EXPECT_GT(moved / static_cast<double>(a.dirs.size()), 0.05);
}

TEST(SimSensor, KinectFacingAWallSeesOnlyTheWallWithEveryPixel) {
  auto sim = simulator_from(R"(
name: wall
world: indoor
sensor: { type: kinect, dropout: 0, range_noise: 0, range_noise_per_m: 0,
          T_imu_lidar: { xyz: [0.05, 0, 0], rpy_deg: [-90, 0, -90] } }
trajectory: { start: [20.5, 8.5, 0], sway: 0 }
duration: 1
)");
  ASSERT_TRUE(sim);
  PointCloud scan;
  sim->make_scan(5, scan);
  ASSERT_EQ(scan.size(), 128u * 112u);  // every ray hits the wall at x = 21.9, 1.35 m ahead
  const Isometry3 T_world_lidar = sim->trajectory().pose(0.5) * sim->scenario().T_imu_lidar;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Vector3 p = T_world_lidar * scan.points[i].cast<double>();
    ASSERT_NEAR(p.x(), 21.9, 1e-4) << i;  // one plane: complete degeneration
    const double r = scan.points[i].norm();
    ASSERT_GE(r, 0.5);
    ASSERT_LE(r, 5.5);
    ASSERT_EQ(scan.times[i], 0.0f);  // global shutter
  }
  EXPECT_FALSE(scan.has_intensities());
}

TEST(SimSensor, ScansHonourRangeFieldOfViewAndChannels) {
  struct Case {
    const char* model;
    double min_range, max_range, v_min, v_max;
    bool rings;
  };
  for (const Case& c : {Case{"mid360", 0.1, 40.0, -7.0, 52.0, false}, Case{"vlp16", 0.5, 100.0, -15.0, 15.0, true},
                        Case{"os128", 0.3, 120.0, -22.5, 22.5, true}}) {
    auto sim = simulator_from(std::string(R"(
name: ranges
world: campus
sensor: )") + c.model + R"(
trajectory: { start: [170, 100, 30] }
duration: 1
)");
    ASSERT_TRUE(sim);
    PointCloud scan;
    sim->make_scan(3, scan);
    RayPattern pattern;
    sim->sensor().pattern(3, pattern);
    EXPECT_GT(scan.size(), pattern.dirs.size() / 10) << c.model;
    EXPECT_LE(scan.size(), pattern.dirs.size()) << c.model;
    ASSERT_TRUE(scan.consistent());
    ASSERT_EQ(scan.times.size(), scan.size());
    ASSERT_EQ(scan.has_intensities(), true);
    ASSERT_EQ(scan.has_rings(), c.rings) << c.model;
    double far = 0.0;
    for (std::size_t i = 0; i < scan.size(); ++i) {
      const double r = scan.points[i].norm();
      ASSERT_GE(r, c.min_range) << c.model;
      ASSERT_LE(r, c.max_range) << c.model;
      const double el = elevation_deg(scan.points[i]);
      ASSERT_GE(el, c.v_min - 1e-3) << c.model;
      ASSERT_LE(el, c.v_max + 1e-3) << c.model;
      ASSERT_GE(scan.times[i], 0.0f);
      ASSERT_LT(scan.times[i], 0.1f);
      far = std::max(far, r);
    }
    EXPECT_GT(far, 20.0) << c.model;
  }
}

TEST(SimSensor, EachPointIsMeasuredFromThePoseAtItsOwnTime) {
  // Shaking at 5 rad/s: a 100 ms sweep turns the sensor by tens of degrees.
  auto sim = simulator_from(R"(
name: distortion
world: campus
sensor: { type: mid360, dropout: 0, range_noise: 0 }
trajectory: { start: [170, 100, 0] }
challenges: [ { type: shaking, start: 0.5, end: 4.5, rate: 5.0 } ]
duration: 5
)");
  ASSERT_TRUE(sim);
  PointCloud scan;
  const std::size_t k = 25;
  sim->make_scan(k, scan);
  ASSERT_GT(scan.size(), 1000u);
  const double t0 = static_cast<double>(sim->scan_offset_ns(k)) * 1e-9;
  const Isometry3 T_imu_lidar = sim->scenario().T_imu_lidar;
  const Isometry3 T_start = sim->trajectory().pose(t0) * T_imu_lidar;
  double on_surface = 0.0, distortion = 0.0;
  for (std::size_t i = 0; i < scan.size(); i += 7) {
    const Isometry3 T_own = sim->trajectory().pose(t0 + scan.times[i]) * T_imu_lidar;
    const Vector3 p = scan.points[i].cast<double>();
    // Casting again from the pose at the point's own time lands on the point (no noise).
    Hit hit;
    const Vector3 d = T_own.linear() * p.normalized();
    ASSERT_TRUE(sim->world().cast(T_own.translation(), d, 50.0, hit));
    on_surface = std::max(on_surface, std::abs(hit.range - p.norm()));
    distortion += (T_own * p - T_start * p).norm();
  }
  EXPECT_LT(on_surface, 1e-4);
  EXPECT_GT(distortion / (static_cast<double>(scan.size()) / 7.0), 0.1);  // metres: the distortion is real
}

TEST(SimSensor, BlackoutsGiveEmptyScansAndDegenerationLimitsRange) {
  auto sim = simulator_from(R"(
name: dark
world: campus
sensor: mid360
trajectory: { start: [170, 100, 0] }
challenges:
  - { type: blackout, start: 1.0, end: 2.0 }
  - { type: degeneration, start: 3.0, end: 4.0, max_range: 15.0 }
duration: 5
)");
  ASSERT_TRUE(sim);
  PointCloud scan;
  sim->make_scan(9, scan);
  EXPECT_GT(scan.size(), 1000u);
  for (std::size_t k = 10; k < 20; ++k) {
    sim->make_scan(k, scan);
    EXPECT_TRUE(scan.empty()) << k;
  }
  sim->make_scan(35, scan);
  ASSERT_GT(scan.size(), 100u);
  for (const Eigen::Vector3f& p : scan.points) ASSERT_LE(p.norm(), 15.0f);
  const std::vector<DatasetInterval> intervals = sim->intervals();
  ASSERT_EQ(intervals.size(), 2u);
  EXPECT_EQ(intervals[0].label, "blackout");
  EXPECT_DOUBLE_EQ(intervals[0].start, 1.0);
  EXPECT_DOUBLE_EQ(intervals[0].end, 2.0);
}

TEST(SimSensor, PriorMapIsSampledFromSurfacesCroppedAndDefected) {
  auto sim = simulator_from(R"(
name: map
seed: 4
world: indoor
sensor: kinect
map: { spacing: 0.2, noise: 0, remove: [ { min: [15, 12.2], max: [35, 25] } ], missing_objects: 2, phantom_objects: 3,
       defect_radius: 30 }
trajectory: { start: [3, 6.2, 0], waypoints: [[12, 6.2]] }
)");
  ASSERT_TRUE(sim);
  const PointCloud map = sim->make_map();
  ASSERT_GT(map.size(), 10000u);
  const auto& world = dynamic_cast<const AnalyticWorld&>(sim->world());
  std::size_t off_surface = 0;
  for (const Eigen::Vector3f& p : map.points) {
    ASSERT_FALSE(p.x() > 15.0f && p.x() < 35.0f && p.y() > 12.2f && p.y() < 25.0f);  // the cut-out region
    // A surface point: a tiny probe around it finds the inside of something (or it is floor or ceiling).
    const Vector3 q = p.cast<double>();
    bool near = q.z() < 1e-3 || q.z() > 3.0 - 1e-3;
    for (const Vector3& step : {Vector3(0.01, 0, 0), Vector3(-0.01, 0, 0), Vector3(0, 0.01, 0), Vector3(0, -0.01, 0),
                                Vector3(0, 0, 0.01), Vector3(0, 0, -0.01)})
      near = near || world.inside(q + step);
    off_surface += near ? 0 : 1;
  }
  // Only the phantom objects (in the map, not in the world) and missing objects' neighbours are off.
  EXPECT_GT(off_surface, 20u);
  EXPECT_LT(off_surface, map.size() / 20);
}

// The map belongs to the scenario, not to the run: a run cut short gets the same map (its
// defects along the whole route), not one with every defect crowded where the cut run goes.
TEST(SimSensor, TheMapDoesNotDependOnTheDuration) {
  const std::string scenario = R"(
name: map
seed: 4
world: indoor
sensor: kinect
map: { spacing: 0.2, noise: 0.01, missing_objects: 2, phantom_objects: 3, defect_radius: 3 }
trajectory: { start: [3, 6.2, 0], waypoints: [[12, 6.2], [12, 15.0]] })";
  auto whole = simulator_from(scenario);
  auto cut = simulator_from(scenario + "\nduration: 3\n");
  ASSERT_TRUE(whole);
  ASSERT_TRUE(cut);
  ASSERT_GT(whole->duration(), 10.0);
  ASSERT_NEAR(cut->duration(), 3.0, 1e-9);
  const PointCloud a = whole->make_map(), b = cut->make_map();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a.points[i], b.points[i]) << "point " << i;
}

}  // namespace
}  // namespace tether::sim
