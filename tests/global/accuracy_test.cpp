// The global localizers on the simulated scenarios: at places spread over each route, the top
// hypothesis (before any refinement) must lie within 0.5 m and 2 deg of ground truth. Prints the
// success rate, the errors and the time per localization (measured, not asserted).
#include "module_fixture.hpp"
#include "sim_places.hpp"

#include <tether/global_localizer.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>

namespace tether::test {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) { return std::chrono::duration<double, std::milli>(Clock::now() - start).count(); }

struct Case {
  std::string scenario;
  std::string module;
  std::string yaml;
  std::size_t places = 8;
  int frames = 1;               ///< frames accumulated per scan (a local map, as odometry over the gravity window gives)
  std::size_t min_success = 6;  ///< of `places`
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.module << "/" << c.scenario; }

class GlobalAccuracy : public ::testing::TestWithParam<Case> {};

// fpfh_ransac on the campus: coarser voxels and wider descriptors than indoors (0.25 m map
// spacing, 40 m scans), so that the map's descriptors take seconds, not minutes.
constexpr const char* kFpfhOutdoor =
    "{map_voxel: 0.5, scan_voxel: 0.5, keypoint_voxel: 1.5, normal_radius: 1.5, feature_radius: 3.0, inlier_distance: 0.6}";

// scan_context indoors (the Kinect's 5.5 m, the 3 m ceiling left out) and on the campus (the
// MID-360's 40 m, places every 2 m).
constexpr const char* kScanContextIndoor =
    "{max_radius: 6.0, rings: 12, place_spacing: 0.5, sensor_height: 1.25, max_height: 2.4}";
constexpr const char* kScanContextOutdoor =
    "{max_radius: 30.0, place_spacing: 2.0, sensor_height: 1.3, map_voxel: 0.4, refine_distance: 1.5}";

TEST_P(GlobalAccuracy, TopHypothesisWithinHalfMetreAndTwoDegrees) {
  const Case& c = GetParam();
  SimScenario& scenario = sim_scenario(c.scenario);
  auto localizer = make_configured<GlobalLocalizer>(c.module, c.yaml);
  ASSERT_TRUE(localizer.is_ok()) << localizer.status().to_string();
  auto start = Clock::now();
  ASSERT_TRUE((*localizer)->set_map(scenario.map, "").is_ok());
  const double map_ms = ms_since(start);

  std::size_t success = 0, tried = 0;
  double total_ms = 0.0, max_ms = 0.0;
#ifdef TETHER_GLOBAL_QUICK  // sanitizer builds: two places, the code paths are the same
  const std::size_t places = 2, min_success = 1;
#else
  const std::size_t places = c.places, min_success = c.min_success;
#endif
  for (std::size_t k : spread_places(*scenario.sim, places)) {
    Place place = make_place(*scenario.sim, k, c.frames);
    while (place.scan.empty()) place = make_place(*scenario.sim, ++k, c.frames);  // blackouts
    std::vector<PoseHypothesis> ranked;
    start = Clock::now();
    const Status status = (*localizer)->localize(place.scan, GlobalSearchHint{}, 5, ranked);
    const double ms = ms_since(start);
    ASSERT_TRUE(status.is_ok()) << status.to_string();
    total_ms += ms;
    max_ms = std::max(max_ms, ms);
    ++tried;
    const Vector3 t = place.T_world_imu.translation();
    if (ranked.empty()) {
      std::printf("  %s scan %zu at (%.1f, %.1f): no hypothesis (%.0f ms)\n", c.scenario.c_str(), k, t.x(), t.y(), ms);
      continue;
    }
    const PoseError e = pose_error(ranked.front().T_world_imu, place.T_world_imu);
    const bool ok = e.xy < 0.5 && e.yaw < 2.0 * M_PI / 180.0;
    success += ok ? 1 : 0;
    int truth_rank = -1;  // where the truth is among the hypotheses, when not first
    for (std::size_t i = 0; i < ranked.size() && truth_rank < 0; ++i) {
      const PoseError ei = pose_error(ranked[i].T_world_imu, place.T_world_imu);
      if (ei.xy < 0.5 && ei.yaw < 2.0 * M_PI / 180.0) truth_rank = static_cast<int>(i);
    }
    if (!ok) std::printf("  (the truth is hypothesis %d, -1: none)\n", truth_rank);
    std::printf(
        "  %s scan %zu at (%.1f, %.1f): %s xy %.2f m, z %.2f m, yaw %.2f deg, score %.3f, overlap %.3f, next %.3f/%.3f, %zu hyp, "
        "%.0f ms\n",
        c.scenario.c_str(), k, t.x(), t.y(), ok ? "ok  " : "FAIL", e.xy, e.z, e.yaw * 180.0 / M_PI, ranked.front().score,
        ranked.front().overlap, ranked.size() > 1 ? ranked[1].score : 0.0, ranked.size() > 1 ? ranked[1].overlap : 0.0,
        ranked.size(), ms);
  }
  std::printf(
      "%s on %s: %zu/%zu within 0.5 m and 2 deg; %.0f ms per localization (max %.0f); map preprocessing %.0f ms (%zu points)\n",
      c.module.c_str(), c.scenario.c_str(), success, tried, total_ms / static_cast<double>(std::max<std::size_t>(tried, 1)),
      max_ms, map_ms, scenario.map.size());
  EXPECT_GE(success, min_success);
}

INSTANTIATE_TEST_SUITE_P(Sim, GlobalAccuracy,
                         ::testing::Values(Case{"outdoor_01", "bbs2d", "{}", 8, 1, 5}, Case{"outdoor_02", "bbs2d", "{}", 8, 1, 4},
                                           // Hess's full-resolution pyramid (the default before block levels).
                                           Case{"outdoor_01", "bbs2d", "{depth: 6, sliding_levels: 6}", 4, 1, 3},
                                           Case{"indoor_easy", "bbs4d", "{}", 4, 50, 3},
                                           Case{"indoor_hard", "bbs4d", "{}", 4, 50, 1},
                                           // 2/4 measured: the other two find a look-alike room (see the README).
                                           Case{"indoor_easy", "fpfh_ransac", "{}", 4, 50, 2},
                                           // 3/5 measured (the other two: look-alike places, see the README).
                                           Case{"outdoor_01", "scan_context", kScanContextOutdoor, 5, 10, 2}),
                         [](const ::testing::TestParamInfo<Case>& param_info) {
                           const Case& c = param_info.param;
                           return c.module + "_" + c.scenario + (c.yaml == "{}" || c.module != "bbs2d" ? "" : "_sliding");
                         });

// Two threads share the search (and its threshold); the best hypothesis is the one of a single
// thread, at every place tried.
TEST(GlobalThreads, TwoThreadsFindTheSameBest) {
  SimScenario& scenario = sim_scenario("outdoor_02");
  auto one = make_configured<GlobalLocalizer>("bbs2d", Config::parse("{}", "test.yaml"), "", 1);
  auto two = make_configured<GlobalLocalizer>("bbs2d", Config::parse("{}", "test.yaml"), "", 2);
  ASSERT_TRUE(one.is_ok() && two.is_ok());
  ASSERT_TRUE((*one)->set_map(scenario.map, "").is_ok());
  ASSERT_TRUE((*two)->set_map(scenario.map, "").is_ok());
  for (std::size_t k : spread_places(*scenario.sim, 2)) {
    Place place = make_place(*scenario.sim, k);
    while (place.scan.empty()) place = make_place(*scenario.sim, ++k);
    std::vector<PoseHypothesis> a, b;
    ASSERT_TRUE((*one)->localize(place.scan, GlobalSearchHint{}, 5, a).is_ok());
    ASSERT_TRUE((*two)->localize(place.scan, GlobalSearchHint{}, 5, b).is_ok());
    ASSERT_EQ(a.empty(), b.empty()) << "scan " << k;
    if (a.empty()) continue;
    EXPECT_DOUBLE_EQ(a.front().score, b.front().score) << "scan " << k;
    EXPECT_LT((a.front().T_world_imu.translation() - b.front().T_world_imu.translation()).norm(), 1e-9) << "scan " << k;
  }
}

// A hint (position and radius) narrows the window: around the truth it still finds it; around a
// wrong place every hypothesis stays inside the circle.
TEST(GlobalHint, NarrowsTheSearchWindow) {
  SimScenario& scenario = sim_scenario("outdoor_01");
  auto localizer = make_configured<GlobalLocalizer>("bbs2d", "{}");
  ASSERT_TRUE(localizer.is_ok()) << localizer.status().to_string();
  ASSERT_TRUE((*localizer)->set_map(scenario.map, "").is_ok());
  std::size_t k = spread_places(*scenario.sim, 5)[2];
  Place place = make_place(*scenario.sim, k);
  while (place.scan.empty()) place = make_place(*scenario.sim, ++k);
  const Vector3 truth = place.T_world_imu.translation();

  GlobalSearchHint near;
  near.has_position = true;
  near.position = truth + Vector3(4.0, -3.0, 0.0);
  near.radius = 10.0;
  std::vector<PoseHypothesis> ranked;
  auto start = Clock::now();
  ASSERT_TRUE((*localizer)->localize(place.scan, near, 5, ranked).is_ok());
  const double hinted_ms = ms_since(start);
  ASSERT_FALSE(ranked.empty());
  const PoseError e = pose_error(ranked.front().T_world_imu, place.T_world_imu);
  EXPECT_LT(e.xy, 0.5);
  EXPECT_LT(e.yaw, 2.0 * M_PI / 180.0);
  std::printf("hint of 10 m radius: xy %.2f m, yaw %.2f deg, %.0f ms\n", e.xy, e.yaw * 180.0 / M_PI, hinted_ms);

  GlobalSearchHint away;
  away.has_position = true;
  away.position = truth + Vector3(0.0, 60.0, 0.0);
  away.radius = 5.0;
  ASSERT_TRUE((*localizer)->localize(place.scan, away, 5, ranked).is_ok());
  for (const PoseHypothesis& h : ranked) {
    EXPECT_LE((h.T_world_imu.translation() - away.position).head<2>().norm(), away.radius + 0.5);
    EXPECT_GT((h.T_world_imu.translation() - truth).head<2>().norm(), 50.0);
  }
}

}  // namespace
}  // namespace tether::test

namespace tether::test {
namespace {

// The comparison of fpfh_ransac and scan_context with bbs4d (measured, nothing asserted; run by hand:
// --gtest_also_run_disabled_tests --gtest_filter='*Compare*'): success within 0.5 m and 2 deg of
// the top hypothesis, search time median and max, map preparation cold and from the cache.
// TETHER_COMPARE_PLACES, _ONLY (scenario/module), _FPFH (more fpfh_ransac keys), _SC (more
// scan_context keys), _HINT (radius).
TEST(GlobalCompare, DISABLED_FpfhRansacAndBbs4d) {
  struct Run {
    std::string scenario, module, yaml;
    int frames;
  };
  const char* env_places = std::getenv("TETHER_COMPARE_PLACES");
  const std::size_t places = env_places ? std::strtoul(env_places, nullptr, 10) : 5;
  const char* env_hypotheses = std::getenv("TETHER_COMPARE_HYPOTHESES");  // asked for (the truth's rank among them)
  const std::size_t compare_hypotheses = env_hypotheses ? std::strtoul(env_hypotheses, nullptr, 10) : 5;
  for (const Run& r :
       {Run{"indoor_easy", "fpfh_ransac", "{}", 50}, Run{"indoor_easy", "bbs4d", "{}", 50},
        Run{"outdoor_01", "fpfh_ransac", kFpfhOutdoor, 10}, Run{"outdoor_01", "bbs4d", "{}", 10},
        Run{"indoor_easy", "scan_context", kScanContextIndoor, 50}, Run{"outdoor_01", "scan_context", kScanContextOutdoor, 10}}) {
    const char* only = std::getenv("TETHER_COMPARE_ONLY");
    if (only && (r.scenario + "/" + r.module).find(only) == std::string::npos) continue;
    std::string yaml = r.yaml;  // TETHER_COMPARE_FPFH: more keys for fpfh_ransac, e.g. "dof: 4"
    const char* extra = std::getenv("TETHER_COMPARE_FPFH");
    if (extra && r.module == "fpfh_ransac") yaml = yaml.substr(0, yaml.size() - 1) + (yaml == "{}" ? "" : ", ") + extra + "}";
    const char* extra_sc = std::getenv("TETHER_COMPARE_SC");  // e.g. "refine_iterations: 0"
    if (extra_sc && r.module == "scan_context") yaml = yaml.substr(0, yaml.size() - 1) + ", " + extra_sc + "}";
    SimScenario& scenario = sim_scenario(r.scenario);
    TempDir dir;
    double prep_ms[2] = {0.0, 0.0};
    std::shared_ptr<GlobalLocalizer> localizer;
    for (int pass = 0; pass < 2; ++pass) {
      auto made = make_configured<GlobalLocalizer>(r.module, Config::parse(yaml, "test.yaml"), "", 2);
      ASSERT_TRUE(made.is_ok()) << made.status().to_string();
      localizer = *made;
      const auto start = Clock::now();
      ASSERT_TRUE(localizer->set_map(scenario.map, dir.file("map.pcd")).is_ok());
      prep_ms[pass] = ms_since(start);
    }
    std::vector<double> times;
    std::size_t success = 0;
    for (std::size_t k : spread_places(*scenario.sim, places)) {
      Place place = make_place(*scenario.sim, k, r.frames);
      while (place.scan.empty()) place = make_place(*scenario.sim, ++k, r.frames);
      std::vector<PoseHypothesis> ranked;
      GlobalSearchHint hint;  // TETHER_COMPARE_HINT=<radius>: a hint 3.6 m off the truth
      if (const char* radius = std::getenv("TETHER_COMPARE_HINT")) {
        hint.has_position = true;
        hint.position = place.T_world_imu.translation() + Vector3(3.0, -2.0, 0.0);
        hint.radius = std::atof(radius);
      }
      const auto start = Clock::now();
      ASSERT_TRUE(localizer->localize(place.scan, hint, compare_hypotheses, ranked).is_ok());
      times.push_back(ms_since(start));
      bool ok = false;
      PoseError e;
      if (!ranked.empty()) {
        e = pose_error(ranked.front().T_world_imu, place.T_world_imu);
        ok = e.xy < 0.5 && e.yaw < 2.0 * M_PI / 180.0;
      }
      success += ok ? 1 : 0;
      int truth_rank = -1;  // where the truth is among the hypotheses (-1: none)
      for (std::size_t i = 0; i < ranked.size() && truth_rank < 0; ++i) {
        const PoseError ei = pose_error(ranked[i].T_world_imu, place.T_world_imu);
        if (ei.xy < 0.5 && ei.yaw < 2.0 * M_PI / 180.0) truth_rank = static_cast<int>(i);
      }
      std::printf("  %s %s scan %zu: %s xy %.2f yaw %.2f deg overlap %.3f, truth at %d of %zu, %.0f ms\n", r.module.c_str(),
                  r.scenario.c_str(), k, ranked.empty() ? "none" : (ok ? "ok  " : "FAIL"), e.xy, e.yaw * 180.0 / M_PI,
                  ranked.empty() ? 0.0 : ranked.front().overlap, truth_rank, ranked.size(), times.back());
      std::fflush(stdout);
    }
    std::vector<double> sorted = times;
    std::sort(sorted.begin(), sorted.end());
    std::printf(
        "COMPARE %s %s: %zu/%zu within 0.5 m / 2 deg; search median %.0f ms, max %.0f ms; map prep cold %.0f ms, cached %.0f "
        "ms\n",
        r.scenario.c_str(), r.module.c_str(), success, times.size(), sorted.empty() ? 0.0 : sorted[sorted.size() / 2],
        sorted.empty() ? 0.0 : sorted.back(), prep_ms[0], prep_ms[1]);
    std::fflush(stdout);
  }
}

}  // namespace
}  // namespace tether::test
