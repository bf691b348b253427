// The map preprocessing cache of the global localizers: written on the first set_map, read on the
// next with identical results, rebuilt when the parameters or the map change, and rebuilt with a
// warning (never an error) when the file is corrupt, truncated or cannot be written.
#include "module_fixture.hpp"
#include "sim_places.hpp"

#include <tether/global_localizer.hpp>

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>

namespace tether::test {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::vector<fs::path> cache_files(const std::string& dir) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".tglobal") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

ino_t inode(const fs::path& p) {
  struct stat st {};
  ::stat(p.c_str(), &st);
  return st.st_ino;
}

struct CachedRun {
  Status status;
  double set_map_ms = 0.0;
  std::vector<PoseHypothesis> ranked;
};

// A hint around the truth keeps each search short: the cache is what is tested here.
GlobalSearchHint hint_near(const Place& place) {
  GlobalSearchHint hint;
  hint.has_position = true;
  hint.position = place.T_world_imu.translation();
  hint.radius = 3.0;
  return hint;
}

CachedRun run_once(const std::string& module, const std::string& yaml, const PointCloud& map, const std::string& cache,
                   const Place& place) {
  CachedRun r;
  auto localizer = make_configured<GlobalLocalizer>(module, yaml);
  if (!localizer) {
    r.status = localizer.status();
    return r;
  }
  const auto start = Clock::now();
  r.status = (*localizer)->set_map(map, cache);
  r.set_map_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  if (r.status) r.status = (*localizer)->localize(place.scan, hint_near(place), 3, r.ranked);
  return r;
}

void expect_same(const std::vector<PoseHypothesis>& a, const std::vector<PoseHypothesis>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(a[i].T_world_imu.isApprox(b[i].T_world_imu, 1e-12));
    EXPECT_EQ(a[i].score, b[i].score);
    EXPECT_EQ(a[i].overlap, b[i].overlap);
  }
}

struct CacheCase {
  std::string module;
  std::string base;          ///< the configuration every other run changes one key of
  std::string map_param;     ///< a parameter that shapes the cached map structures
  std::string search_param;  ///< one that only the search reads
};

void PrintTo(const CacheCase& c, std::ostream* os) { *os << c.module; }

class GlobalCache : public ::testing::TestWithParam<CacheCase> {};

// fpfh_ransac coarse and on two threads: the test prepares the map eight times.
#define TETHER_FPFH_BASE "threads: 2, normal_radius: 0.9, feature_radius: 1.5"

TEST_P(GlobalCache, WrittenReadRebuiltAndCorruptionSurvived) {
  const std::string module = GetParam().module;
  SimScenario& indoor = sim_scenario("indoor_easy");
  const Place place = make_place(*indoor.sim, spread_places(*indoor.sim, 3)[1]);
  TempDir dir;
  const std::string cache = dir.file("map.pcd");

  const CachedRun uncached = run_once(module, GetParam().base, indoor.map, "", place);
  ASSERT_TRUE(uncached.status.is_ok()) << uncached.status.to_string();
  EXPECT_TRUE(cache_files(dir.path()).empty());

  const CachedRun first = run_once(module, GetParam().base, indoor.map, cache, place);
  ASSERT_TRUE(first.status.is_ok()) << first.status.to_string();
  auto files = cache_files(dir.path());
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0].filename().string().rfind("map.pcd." + module + ".", 0), 0u) << files[0];
  expect_same(first.ranked, uncached.ranked);
  const ino_t written = inode(files[0]);

  // Read back: the same file (not rewritten), the same hypotheses.
  const CachedRun second = run_once(module, GetParam().base, indoor.map, cache, place);
  ASSERT_TRUE(second.status.is_ok());
  EXPECT_EQ(inode(files[0]), written);
  expect_same(second.ranked, uncached.ranked);
  std::printf("%s: map preprocessing %.1f ms, cache load %.1f ms (%ju bytes)\n", module.c_str(), first.set_map_ms,
              second.set_map_ms, static_cast<std::uintmax_t>(fs::file_size(files[0])));

  // Other parameters: another file, the first one untouched.
  const CachedRun coarser = run_once(module, GetParam().map_param, indoor.map, cache, place);
  ASSERT_TRUE(coarser.status.is_ok());
  EXPECT_EQ(cache_files(dir.path()).size(), 2u);
  EXPECT_EQ(inode(files[0]), written);
  // Search-only parameters do not touch the cache.
  const CachedRun fewer = run_once(module, GetParam().search_param, indoor.map, cache, place);
  ASSERT_TRUE(fewer.status.is_ok());
  EXPECT_EQ(cache_files(dir.path()).size(), 2u);

  // Another map (one point moved): another key.
  PointCloud moved = indoor.map;
  moved.points[moved.size() / 2].x() += 0.5f;
  ASSERT_TRUE(run_once(module, GetParam().base, moved, cache, place).status.is_ok());
  EXPECT_EQ(cache_files(dir.path()).size(), 3u);

  // Corrupt payload, then a truncated file, then garbage: each rebuilt (and rewritten).
  const auto corrupt = [&](const std::function<void(std::string&)>& damage) {
    std::string bytes;
    {
      std::ifstream in(files[0], std::ios::binary);
      bytes.assign(std::istreambuf_iterator<char>(in), {});
    }
    damage(bytes);
    std::ofstream(files[0], std::ios::binary | std::ios::trunc) << bytes;
    const ino_t damaged = inode(files[0]);
    const CachedRun rebuilt = run_once(module, GetParam().base, indoor.map, cache, place);
    ASSERT_TRUE(rebuilt.status.is_ok()) << rebuilt.status.to_string();
    expect_same(rebuilt.ranked, uncached.ranked);
    EXPECT_NE(inode(files[0]), damaged) << "a damaged cache is rewritten";
  };
  corrupt([](std::string& b) { b[b.size() / 2] = static_cast<char>(b[b.size() / 2] ^ 0x5a); });
  corrupt([](std::string& b) { b.resize(b.size() / 3); });
  corrupt([](std::string& b) { b = "not a cache"; });

  // A cache that cannot be written is a warning only.
  const CachedRun unwritable = run_once(module, GetParam().base, indoor.map, dir.file("no/such/folder/map.pcd"), place);
  ASSERT_TRUE(unwritable.status.is_ok()) << unwritable.status.to_string();
  expect_same(unwritable.ranked, uncached.ranked);
}

INSTANTIATE_TEST_SUITE_P(Modules, GlobalCache,
                         ::testing::Values(CacheCase{"bbs2d", "{}", "resolution: 0.3", "min_score: 0.2"},
                                           CacheCase{"bbs4d", "{}", "resolution: 0.3", "min_score: 0.2"},
                                           CacheCase{"fpfh_ransac", "{" TETHER_FPFH_BASE ", map_voxel: 0.6}",
                                                     "{" TETHER_FPFH_BASE ", map_voxel: 0.7}",
                                                     "{" TETHER_FPFH_BASE ", map_voxel: 0.6, iterations: 10000}"}),
                         [](const ::testing::TestParamInfo<CacheCase>& param_info) { return param_info.param.module; });

}  // namespace
}  // namespace tether::test
