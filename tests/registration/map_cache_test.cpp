// The map-model cache (core/engine/include/tether/engine/map_cache.hpp) with the in-tree backends.
#include "conformance/test_scenes.hpp"

#include <tether/engine/host.hpp>
#include <tether/io.hpp>
#include <tether/engine/map_cache.hpp>

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace tether::testing {
namespace {

namespace fs = std::filesystem;

std::shared_ptr<RegistrationBackend> backend(const std::string& module, const std::string& yaml) {
  static ModuleHost host;
  auto info = host.find(ModuleKind::kRegistration, module);
  EXPECT_TRUE(info.is_ok()) << info.status().to_string();
  if (!info) return nullptr;
  auto created = host.create<RegistrationBackend>(module);
  EXPECT_TRUE(created.is_ok()) << created.status().to_string();
  if (!created) return nullptr;
  ModuleContext context;
  context.num_threads = 2;
  const Status status = (*created)->configure(with_defaults(Config::parse(yaml), info->params), context);
  EXPECT_TRUE(status.is_ok()) << status.to_string();
  return status ? *created : nullptr;
}

class MapCacheTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tether_map_cache_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    map_path_ = (dir_ / "map.pcd").string();
    ASSERT_TRUE(write_pcd(map_path_, make_corridor(20.0, 2.0, 2.5, 0.1, 0.005, 1)).is_ok());
    backend_ = backend(GetParam(), "{resolution: 1.0}");
    ASSERT_NE(backend_, nullptr);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string dir_string() const { return dir_.string(); }

  double cost_of(const TargetModel& target) const {
    auto source = backend_->build_source(make_corridor(20.0, 2.0, 2.5, 0.1, 0.005, 9));
    EXPECT_TRUE(source.is_ok());
    Isometry3 T = Isometry3::Identity();
    T.translation() = Vector3(0.05, -0.03, 0.02);
    RegistrationTerms terms;
    EXPECT_TRUE(backend_->evaluate(target, **source, T, terms).is_ok());
    return terms.cost;
  }

  fs::path dir_;
  std::string map_path_;
  std::shared_ptr<RegistrationBackend> backend_;
};

TEST_P(MapCacheTest, BuildsOnceThenLoadsWithoutReadingTheMap) {
  int loads = 0;
  const MapLoader loader = [&](const std::string& path) {
    ++loads;
    return read_point_cloud(path);
  };
  MapCacheReport first;
  auto built = load_or_build_map_target(*backend_, map_path_, loader, {}, &first);
  ASSERT_TRUE(built.is_ok()) << built.status().to_string();
  EXPECT_FALSE(first.loaded_from_cache);
  EXPECT_TRUE(first.cache_written) << first.warning;
  EXPECT_EQ(first.cache_path, default_map_cache_path(*backend_, map_path_));
  EXPECT_TRUE(fs::exists(first.cache_path));
  EXPECT_EQ(loads, 1);

  MapCacheReport second;
  auto cached = load_or_build_map_target(*backend_, map_path_, loader, {}, &second);
  ASSERT_TRUE(cached.is_ok()) << cached.status().to_string();
  EXPECT_TRUE(second.loaded_from_cache) << second.rebuild_reason;
  EXPECT_FALSE(second.cache_written);
  EXPECT_EQ(loads, 1);
  EXPECT_EQ((*cached)->size(), (*built)->size());
  EXPECT_NEAR(cost_of(**cached), cost_of(**built), 1e-9 * cost_of(**built));
  // The default loader reads the map when it must.
  MapCacheOptions rebuild;
  rebuild.read_cache = false;
  MapCacheReport third;
  ASSERT_TRUE(load_or_build_map_target(*backend_, map_path_, nullptr, rebuild, &third).is_ok());
  EXPECT_FALSE(third.loaded_from_cache);
}

TEST_P(MapCacheTest, RebuildsWhenTheMapChanges) {
  ASSERT_TRUE(load_or_build_map_target(*backend_, map_path_).is_ok());
  ASSERT_TRUE(write_pcd(map_path_, make_corridor(24.0, 2.0, 2.5, 0.1, 0.005, 2)).is_ok());
  MapCacheReport report;
  auto rebuilt = load_or_build_map_target(*backend_, map_path_, nullptr, {}, &report);
  ASSERT_TRUE(rebuilt.is_ok()) << rebuilt.status().to_string();
  EXPECT_FALSE(report.loaded_from_cache);
  EXPECT_NE(report.rebuild_reason.find("another map"), std::string::npos) << report.rebuild_reason;
  EXPECT_TRUE(report.cache_written);
  MapCacheReport again;
  ASSERT_TRUE(load_or_build_map_target(*backend_, map_path_, nullptr, {}, &again).is_ok());
  EXPECT_TRUE(again.loaded_from_cache);
}

TEST_P(MapCacheTest, RebuildsWhenTheParametersChange) {
  MapCacheReport first;
  ASSERT_TRUE(load_or_build_map_target(*backend_, map_path_, nullptr, {}, &first).is_ok());
  auto other = backend(GetParam(), "{resolution: 0.5}");
  ASSERT_NE(other, nullptr);
  EXPECT_NE(other->target_fingerprint(), backend_->target_fingerprint());
  // Its own default cache file: both caches coexist.
  MapCacheReport second;
  ASSERT_TRUE(load_or_build_map_target(*other, map_path_, nullptr, {}, &second).is_ok());
  EXPECT_FALSE(second.loaded_from_cache);
  EXPECT_NE(second.cache_path, first.cache_path);
  // Forced into the first backend's cache file, the key tells them apart.
  MapCacheOptions shared;
  shared.cache_path = first.cache_path;
  MapCacheReport third;
  ASSERT_TRUE(load_or_build_map_target(*other, map_path_, nullptr, shared, &third).is_ok());
  EXPECT_FALSE(third.loaded_from_cache);
  EXPECT_NE(third.rebuild_reason.find("parameters"), std::string::npos) << third.rebuild_reason;
}

TEST_P(MapCacheTest, CorruptOrTruncatedCachesAreRebuilt) {
  MapCacheReport first;
  ASSERT_TRUE(load_or_build_map_target(*backend_, map_path_, nullptr, {}, &first).is_ok());
  const auto size = fs::file_size(first.cache_path);
  fs::resize_file(first.cache_path, size / 2);
  MapCacheReport truncated;
  ASSERT_TRUE(load_or_build_map_target(*backend_, map_path_, nullptr, {}, &truncated).is_ok());
  EXPECT_FALSE(truncated.loaded_from_cache);
  EXPECT_TRUE(truncated.cache_written);
  {
    // Flip a byte near the end of the payload.
    std::fstream file(first.cache_path, std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(static_cast<std::streamoff>(fs::file_size(first.cache_path) - 20));
    file.put('\x5a');
  }
  MapCacheReport corrupt;
  auto rebuilt = load_or_build_map_target(*backend_, map_path_, nullptr, {}, &corrupt);
  ASSERT_TRUE(rebuilt.is_ok()) << rebuilt.status().to_string();
  EXPECT_FALSE(corrupt.loaded_from_cache);
  EXPECT_FALSE(corrupt.rebuild_reason.empty());
  std::ofstream(first.cache_path, std::ios::trunc) << "garbage";
  MapCacheReport garbage;
  ASSERT_TRUE(load_or_build_map_target(*backend_, map_path_, nullptr, {}, &garbage).is_ok());
  EXPECT_FALSE(garbage.loaded_from_cache);
}

TEST_P(MapCacheTest, AnUnwritableCacheIsAWarningNotAnError) {
  MapCacheOptions options;
  options.cache_path = (dir_ / "no_such_folder" / "map.tmapcache").string();
  MapCacheReport report;
  auto target = load_or_build_map_target(*backend_, map_path_, nullptr, options, &report);
  ASSERT_TRUE(target.is_ok()) << target.status().to_string();
  EXPECT_FALSE(report.cache_written);
  EXPECT_FALSE(report.warning.empty());
  EXPECT_GT((*target)->size(), 0u);
}

TEST_P(MapCacheTest, AMissingOrBadMapIsAnError) {
  auto missing = load_or_build_map_target(*backend_, (dir_ / "nope.pcd").string());
  ASSERT_FALSE(missing.is_ok());
  EXPECT_EQ(missing.status().code(), Status::Code::kNotFound);
  const std::string bad = (dir_ / "empty.pcd").string();
  ASSERT_TRUE(write_pcd(bad, PointCloud{}).is_ok());
  auto empty = load_or_build_map_target(*backend_, bad);
  ASSERT_FALSE(empty.is_ok());
  EXPECT_NE(empty.status().message().find("empty.pcd"), std::string::npos) << empty.status().message();
  EXPECT_FALSE(fs::exists(default_map_cache_path(*backend_, bad)));
}

INSTANTIATE_TEST_SUITE_P(InTree, MapCacheTest, ::testing::Values("vgicp", "ndt"));

}  // namespace
}  // namespace tether::testing
