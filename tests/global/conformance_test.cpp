// The conformance suite of global localizers: what every GlobalLocalizer module must do, run on
// the in-tree ones (bbs2d, bbs4d, fpfh_ransac, scan_context) and on one built out of tree (map_centroid, see
// external_module/). Bad input (no map, an empty scan, a scan of the floor alone, a map of
// another place: no hypothesis or one that verification refuses, never a confident wrong one),
// the hint's circle, a tilted start (6-DoF modules), determinism for a thread count, and the
// map cache (round trip, a corrupt file rebuilt). Accuracy over whole routes is accuracy_test's;
// the cache's finer cases (parameters, map changes, unwritable folders) are cache_test's.
#include "module_fixture.hpp"
#include "sim_places.hpp"

#include <tether/global_localizer.hpp>

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace tether::test {
namespace {

namespace fs = std::filesystem;

// scan_context on the indoor map: the Kinect's 5.5 m, places every 0.5 m, the ceiling left out.
constexpr const char* kScanContextIndoor =
    "{max_radius: 6.0, rings: 12, place_spacing: 0.5, sensor_height: 1.25, max_height: 2.4}";

// Verification threshold recommended to core: the overlap of a correct top hypothesis is far
// above it on every simulated scenario (see accuracy_test), a wrong place's far below.
constexpr double kRejectOverlap = 0.5;

struct GlobalModule {
  std::string name;
  std::string yaml = "{}";   ///< its configuration for the indoor_easy map
  bool six_dof = false;      ///< estimates roll and pitch (a tilted start)
  bool caches = true;        ///< writes a map cache when given a cache path
  bool finds_places = true;  ///< a real localizer (map_centroid only answers the centroid)
  bool external = false;     ///< built out of tree, loaded from TETHER_EXTERNAL_GLOBAL_DIR
  /// Every hypothesis is the same from run to run, not only the best: branch-and-bound's threads
  /// share a pruning threshold, so which runners-up survive depends on their timing (measured:
  /// bbs2d's lower hypotheses differed once in a full run of this suite).
  bool same_runners_up = true;
};

void PrintTo(const GlobalModule& m, std::ostream* os) { *os << m.name; }

Result<std::shared_ptr<GlobalLocalizer>> make(const GlobalModule& m, int num_threads = 1, const std::string& yaml = "") {
  std::vector<std::string> path = ModuleHost::default_search_path();
  if (m.external) path.insert(path.begin(), TETHER_EXTERNAL_GLOBAL_DIR);
  ModuleContext context;
  context.num_threads = num_threads;
  return ModuleHost(path).create_configured<GlobalLocalizer>(m.name, Config::parse(yaml.empty() ? m.yaml : yaml, "test.yaml"),
                                                             context);
}

PointCloud flat_floor(double half, double step, float z) {
  PointCloud floor;
  for (double x = -half; x <= half; x += step) {
    for (double y = -half; y <= half; y += step) floor.points.emplace_back(x, y, z);
  }
  return floor;
}

/// A place of indoor_easy with several seconds of frames merged (what the engine hands over).
const Place& indoor_place() {
  static const Place place = [] {
    SimScenario& indoor = sim_scenario("indoor_easy");
    return make_place(*indoor.sim, spread_places(*indoor.sim, 3)[1], 50);
  }();
  return place;
}

GlobalSearchHint hint_at(const Vector3& position, double radius) {
  GlobalSearchHint hint;
  hint.has_position = true;
  hint.position = position;
  hint.radius = radius;
  return hint;
}

/// Rotation angle between two poses [rad].
double angle_between(const Isometry3& a, const Isometry3& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

class GlobalConformance : public ::testing::TestWithParam<GlobalModule> {
 protected:
  std::shared_ptr<GlobalLocalizer> made(int num_threads = 1) {
    auto m = make(GetParam(), num_threads);
    EXPECT_TRUE(m.is_ok()) << m.status().to_string();
    return m ? *m : nullptr;
  }
  /// Configured with the indoor_easy map, its preparation cached for the process (a module that
  /// caches builds it once; this suite's own cache test uses a folder of its own).
  std::shared_ptr<GlobalLocalizer> on_indoor_map(int num_threads = 1) {
    static const TempDir shared;
    auto localizer = made(num_threads);
    if (localizer) {
      const Status status = localizer->set_map(sim_scenario("indoor_easy").map, shared.file("indoor_easy.pcd"));
      EXPECT_TRUE(status.is_ok()) << status.to_string();
    }
    return localizer;
  }
};

TEST_P(GlobalConformance, EmptyMapIsAnError) {
  auto localizer = made();
  ASSERT_NE(localizer, nullptr);
  const Status status = localizer->set_map(PointCloud{}, "");
  EXPECT_FALSE(status.is_ok());
  EXPECT_EQ(status.code(), Status::Code::kInsufficientData) << status.to_string();
  // localize() before a map is an error too.
  std::vector<PoseHypothesis> ranked;
  EXPECT_FALSE(localizer->localize(flat_floor(2, 0.5, 0), GlobalSearchHint{}, 1, ranked).is_ok());
}

TEST_P(GlobalConformance, EmptyScanIsAnError) {
  auto localizer = on_indoor_map();
  ASSERT_NE(localizer, nullptr);
  std::vector<PoseHypothesis> ranked(3);
  const Status status = localizer->localize(PointCloud{}, GlobalSearchHint{}, 5, ranked);
  EXPECT_FALSE(status.is_ok());
  EXPECT_EQ(status.code(), Status::Code::kInsufficientData) << status.to_string();
  EXPECT_TRUE(ranked.empty());
}

// A real scan with everything above the floor removed fits the floor anywhere: no hypothesis, or
// none that verification would take. The whole scan near the truth does give the truth.
TEST_P(GlobalConformance, ScanOfTheFloorAloneIsNeverConfident) {
  SimScenario& indoor = sim_scenario("indoor_easy");
  const Place& place = indoor_place();
  const double floor_z = -place.T_world_imu.translation().z();  // the floor is at world z = 0
  PointCloud floor;
  for (const Eigen::Vector3f& p : place.scan.points) {
    if (p.z() < floor_z + 0.1) floor.points.push_back(p);
  }
  ASSERT_GT(floor.size(), 200u);
  auto localizer = on_indoor_map();
  ASSERT_NE(localizer, nullptr);
  std::vector<PoseHypothesis> ranked;
  const GlobalSearchHint near = hint_at(place.T_world_imu.translation(), 3.0);
  ASSERT_TRUE(localizer->localize(floor, near, 5, ranked).is_ok());
  if (!ranked.empty()) {
    EXPECT_LT(ranked.front().overlap, kRejectOverlap) << ranked.size() << " hypotheses";
  }
  (void)indoor;

  if (!GetParam().finds_places) return;
  ASSERT_TRUE(localizer->localize(place.scan, near, 5, ranked).is_ok());
  ASSERT_FALSE(ranked.empty());
  // Near the truth (how near is accuracy_test's: bbs2d's 0.25 m grid is coarse for a room).
  const PoseError e = pose_error(ranked.front().T_world_imu, place.T_world_imu);
  EXPECT_LT(e.xy, 0.5);
  EXPECT_LT(e.yaw, 5.0 * M_PI / 180.0);
  EXPECT_GE(ranked.front().overlap, kRejectOverlap);
}

// Campus scans searched on the indoor floor (near its middle, to bound branch-and-bound's time:
// 40 m scans on a small map score low everywhere, so little is pruned):
// no hypothesis, or one whose overlap verification refuses.
TEST_P(GlobalConformance, MapOfAnotherPlaceIsNeverConfident) {
  SimScenario& campus = sim_scenario("outdoor_01");
  auto localizer = on_indoor_map();
  ASSERT_NE(localizer, nullptr);
  const GlobalSearchHint hint = hint_at(Vector3(20.0, 5.0, 0.0), 1.5);
  std::size_t tried = 0;
  for (std::size_t k : spread_places(*campus.sim, 2)) {
    Place place = make_place(*campus.sim, k);
    while (place.scan.empty()) place = make_place(*campus.sim, ++k);
    std::vector<PoseHypothesis> ranked;
    ASSERT_TRUE(localizer->localize(place.scan, hint, 5, ranked).is_ok());
    ++tried;
    if (ranked.empty()) continue;
    std::printf("  %s, campus scan %zu on the indoor map: score %.3f overlap %.3f\n", GetParam().name.c_str(), k, ranked[0].score,
                ranked[0].overlap);
    EXPECT_LT(ranked[0].overlap, kRejectOverlap) << "scan " << k;
  }
  EXPECT_EQ(tried, 2u);
}

// With a hint, every hypothesis lies in its circle (here one 8 m from the truth, so the truth
// is outside it).
TEST_P(GlobalConformance, HintedSearchStaysInItsRadius) {
  auto localizer = on_indoor_map();
  ASSERT_NE(localizer, nullptr);
  const Place& place = indoor_place();
  const Vector3 truth = place.T_world_imu.translation();
  for (const Vector3& offset : {Vector3(8.0, 0.0, 0.0), Vector3(-8.0, 0.0, 0.0)}) {
    const GlobalSearchHint away = hint_at(truth + offset, 2.0);
    std::vector<PoseHypothesis> ranked;
    ASSERT_TRUE(localizer->localize(place.scan, away, 5, ranked).is_ok());
    for (const PoseHypothesis& h : ranked) {
      EXPECT_LE((h.T_world_imu.translation() - away.position).head<2>().norm(), away.radius + 0.5);
    }
  }
}

// A scan that is not gravity-aligned (12 deg of roll, -8 deg of pitch left in it), searched
// within 5 m of the truth (a rough fix): a 6-DoF module finds the full pose, its tilt included.
TEST_P(GlobalConformance, TiltedStartFindsTheFullPose) {
  if (!GetParam().six_dof) GTEST_SKIP() << GetParam().name << " searches x, y, (z), yaw only";
  auto localizer = on_indoor_map();
  ASSERT_NE(localizer, nullptr);
  const Place& place = indoor_place();
  const Matrix3 R_tilt =
      (Eigen::AngleAxisd(12.0 * M_PI / 180.0, Vector3::UnitX()) * Eigen::AngleAxisd(-8.0 * M_PI / 180.0, Vector3::UnitY()))
          .toRotationMatrix();
  PointCloud tilted;
  for (const Eigen::Vector3f& p : place.scan.points) tilted.points.push_back((R_tilt * p.cast<double>()).cast<float>());
  Isometry3 truth = Isometry3::Identity();  // of the gravity-aligned scan: the IMU's position and yaw
  truth.linear() = Eigen::AngleAxisd(yaw_of(place.T_world_imu), Vector3::UnitZ()).toRotationMatrix() * R_tilt.transpose();
  truth.translation() = place.T_world_imu.translation();
  std::vector<PoseHypothesis> ranked;
  const auto start = std::chrono::steady_clock::now();
  const GlobalSearchHint near = hint_at(truth.translation() + Vector3(2.0, 1.0, 0.0), 5.0);
  ASSERT_TRUE(localizer->localize(tilted, near, 5, ranked).is_ok());
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(ranked.empty());
  const double dt = (ranked.front().T_world_imu.translation() - truth.translation()).norm();
  const double da = angle_between(ranked.front().T_world_imu, truth);
  std::printf("  %s, tilted start: %.2f m, %.2f deg off (overlap %.3f), %.0f ms\n", GetParam().name.c_str(), dt,
              da * 180.0 / M_PI, ranked.front().overlap, ms);
  EXPECT_LT(dt, 0.5);
  EXPECT_LT(da, 2.0 * M_PI / 180.0);
}

// The same input twice, and on a second instance, with two threads: the same best hypothesis, bit
// for bit, and the same runners-up where the module promises them (see same_runners_up).
TEST_P(GlobalConformance, DeterministicForAThreadCount) {
  auto a = on_indoor_map(2);
  auto b = on_indoor_map(2);
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  const Place& place = indoor_place();
  const GlobalSearchHint near = hint_at(place.T_world_imu.translation() + Vector3(1.0, -1.0, 0.0), 3.0);
  std::vector<PoseHypothesis> first, again, other;
  ASSERT_TRUE(a->localize(place.scan, near, 5, first).is_ok());
  ASSERT_TRUE(a->localize(place.scan, near, 5, again).is_ok());
  ASSERT_TRUE(b->localize(place.scan, near, 5, other).is_ok());
  for (const auto* run : {&again, &other}) {
    ASSERT_EQ(run->empty(), first.empty());
    if (GetParam().same_runners_up) {
      ASSERT_EQ(run->size(), first.size());
    }
    if (!GetParam().same_runners_up) {
      // The branch-and-bound modules promise the best up to exact ties (branch_and_bound.hpp):
      // the best score bit for bit. Two poses of that very score (bbs2d's indoor place has them)
      // are found in whichever order the threads meet them, and the first suppresses the other.
      if (!first.empty()) {
        EXPECT_EQ((*run)[0].score, first[0].score);
      }
      continue;
    }
    for (std::size_t i = 0; i < first.size(); ++i) {
      EXPECT_TRUE((*run)[i].T_world_imu.isApprox(first[i].T_world_imu, 1e-12)) << i;
      EXPECT_EQ((*run)[i].score, first[i].score) << i;
      EXPECT_EQ((*run)[i].overlap, first[i].overlap) << i;
    }
  }
}

// A cache path: written once (by a module that caches), read back with the same hypotheses, and
// a damaged file rebuilt and rewritten, never trusted.
TEST_P(GlobalConformance, CacheRoundTripAndCorruptCacheRebuilt) {
  SimScenario& indoor = sim_scenario("indoor_easy");
  const Place& place = indoor_place();
  const GlobalSearchHint near = hint_at(place.T_world_imu.translation(), 3.0);
  TempDir dir;
  const std::string cache = dir.file("map.pcd");
  const auto run = [&](std::vector<PoseHypothesis>& ranked) {
    auto localizer = made();
    ASSERT_NE(localizer, nullptr);
    ASSERT_TRUE(localizer->set_map(indoor.map, cache).is_ok());
    ASSERT_TRUE(localizer->localize(place.scan, near, 3, ranked).is_ok());
  };
  const auto files = [&] {
    std::vector<fs::path> out;
    for (const auto& entry : fs::directory_iterator(dir.path())) out.push_back(entry.path());
    return out;
  };
  const auto same = [](const std::vector<PoseHypothesis>& x, const std::vector<PoseHypothesis>& y) {
    ASSERT_EQ(x.size(), y.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      EXPECT_TRUE(x[i].T_world_imu.isApprox(y[i].T_world_imu, 1e-12)) << i;
      EXPECT_EQ(x[i].score, y[i].score) << i;
    }
  };
  std::vector<PoseHypothesis> built, loaded, rebuilt;
  run(built);
  const std::vector<fs::path> written = files();
  if (!GetParam().caches) {
    EXPECT_TRUE(written.empty());
    run(loaded);
    same(loaded, built);
    return;
  }
  ASSERT_EQ(written.size(), 1u);
  EXPECT_EQ(written[0].filename().string().rfind("map.pcd." + GetParam().name + ".", 0), 0u) << written[0];
  struct stat before {};
  ::stat(written[0].c_str(), &before);
  run(loaded);
  struct stat after {};
  ::stat(written[0].c_str(), &after);
  EXPECT_EQ(after.st_ino, before.st_ino) << "a whole cache is read, not rewritten";
  same(loaded, built);

  std::string bytes;
  {
    std::ifstream in(written[0], std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x5a);
  std::ofstream(written[0], std::ios::binary | std::ios::trunc) << bytes;
  ::stat(written[0].c_str(), &before);
  run(rebuilt);
  same(rebuilt, built);
  ::stat(written[0].c_str(), &after);
  EXPECT_NE(after.st_ino, before.st_ino) << "a damaged cache is rewritten";
}

INSTANTIATE_TEST_SUITE_P(
    Modules, GlobalConformance,
    ::testing::Values(GlobalModule{"bbs2d", "{}", false, true, true, false, false},
                      GlobalModule{"bbs4d", "{z_window: [0.5, 2.5], yaw_step: 1.0}", false, true, true, false, false},
                      GlobalModule{"fpfh_ransac", "{threads: 2}", true}, GlobalModule{"scan_context", kScanContextIndoor, false},
                      GlobalModule{"map_centroid", "{}", false, false, false, true}),
    [](const ::testing::TestParamInfo<GlobalModule>& param_info) { return param_info.param.name; });

}  // namespace
}  // namespace tether::test
