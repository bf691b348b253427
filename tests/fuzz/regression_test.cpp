// The fuzz targets' findings (tests/data/fuzz/<target>/), replayed through the readers as the
// product calls them: each input must give a clear error that names the file (or, for a cache, a
// rebuild with the reason), never a crash. The inputs replay in the fuzz targets too.
#include "common/test_data.hpp"
#include "pyramid_cache.hpp"

#include <tether/cache_file.hpp>
#include <tether/engine/host.hpp>
#include <tether/engine/map_cache.hpp>
#include <tether/io.hpp>

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace tether {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void spit(const fs::path& path, const std::string& data) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
}

/// The inputs of one target, by file name.
std::map<std::string, std::string> inputs(const std::string& target) {
  std::map<std::string, std::string> out;
  for (const auto& entry : fs::directory_iterator(testing::test_data("fuzz/" + target)))
    out[entry.path().filename()] = slurp(entry.path());
  return out;
}

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("tether_fuzz_regression_" + std::to_string(::getpid()))) {
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

// The first byte picks the format, as in fuzz_cloud_file.cpp.
TEST(FuzzRegression, CloudFilesAreRefusedWithTheReason) {
  const std::map<std::string, std::string> expected = {
      {"pcd_area_wraps.pcd", "WIDTH x HEIGHT (8589934592 x 2147483648) is too large"},
      {"pcd_ascii_huge_points.pcd", "truncated: 100000000000000000 points of 3 values cannot fit"},
      {"pcd_compressed_claims_4gib.pcd", "binary_compressed: 2 compressed bytes cannot hold 4294967292"},
      {"pcd_count_wraps_record.pcd", "has COUNT '4611686018427387904' (1..65536)"},
      {"pcd_ring_out_of_range.pcd", "point 0: ring 70000.000000 is not in 0..65535"},
      {"ply_ascii_huge_vertices.ply", "truncated: 100000000000000000 vertices of 3 values cannot fit"},
      {"ply_vertices_wrap_size.ply", "truncated: 576460752303423488 vertices of 32 bytes do not fit"},
  };
  TempDir dir;
  const char* const extensions[] = {".pcd", ".ply", ".bin"};
  std::size_t seen = 0;
  for (const auto& [name, data] : inputs("fuzz_cloud_file")) {
    ASSERT_FALSE(data.empty()) << name;
    const std::string path = (dir / ("input" + std::string(extensions[static_cast<unsigned char>(data[0]) % 3]))).string();
    spit(path, data.substr(1));
    CloudReadReport report;
    auto cloud = read_point_cloud(path, &report);
    if (name == "pcd_x_beyond_float.pcd") {
      // 1e300 is no float: the point is dropped like a non-finite one, not kept at infinity.
      ASSERT_TRUE(cloud) << cloud.status().message();
      ASSERT_EQ(cloud->size(), 1u);
      EXPECT_EQ(cloud->points[0], Eigen::Vector3f(4, 5, 6));
      EXPECT_EQ(report.dropped_non_finite, 1u);
      ++seen;
      continue;
    }
    ASSERT_FALSE(cloud) << name;
    EXPECT_EQ(cloud.status().message().rfind(path + ": ", 0), 0u) << cloud.status().message();
    auto it = expected.find(name);
    ASSERT_NE(it, expected.end()) << "no expectation for " << name << ": " << cloud.status().message();
    EXPECT_NE(cloud.status().message().find(it->second), std::string::npos) << cloud.status().message();
    ++seen;
  }
  EXPECT_EQ(seen, expected.size() + 1);
}

// The first byte picks the reader, as in fuzz_text.cpp (2: TUM, 3: KITTI). strtod reads "inf",
// "nan" and a value beyond double's range ("1e3080") as non-finite numbers: the line is refused.
TEST(FuzzRegression, TrajectoriesWithNonFiniteValuesAreRefusedWithTheLine) {
  const std::map<std::string, std::string> expected = {
      {"found_tum_translation_inf.txt", ":3: non-finite value"},
      {"tum_translation_beyond_double.txt", ":2: non-finite value"},
      {"tum_stamp_inf.txt", ":1: non-finite value"},
      {"kitti_nan.txt", ":2: non-finite value"},
  };
  TempDir dir;
  std::size_t seen = 0;
  for (const auto& [name, data] : inputs("fuzz_text")) {
    SCOPED_TRACE(name);
    const std::string path = (dir / "input.txt").string();
    spit(path, data.substr(1));
    auto poses = data[0] % 4 == 2 ? read_tum(path) : read_kitti(path);
    ASSERT_FALSE(poses);
    auto it = expected.find(name);
    ASSERT_NE(it, expected.end()) << poses.status().message();
    EXPECT_EQ(poses.status().message(), path + it->second) << poses.status().message();
    ++seen;
  }
  EXPECT_EQ(seen, expected.size());
}

// A cache payload that passes the framing (the inputs carry a valid checksum) but not the
// backend's checks: load_target refuses it, and a map cache holding it is rebuilt.
class FuzzRegressionMapCache : public ::testing::TestWithParam<std::string> {};

TEST_P(FuzzRegressionMapCache, ForgedPayloadsAreRebuiltNeverTrusted) {
  const std::string module = GetParam();
  static ModuleHost host;
  auto backend = host.create_configured<RegistrationBackend>(module, Config::parse("{}"));
  ASSERT_TRUE(backend) << backend.status().message();
  const std::map<std::string, std::string> expected = {
      {"empty_marker_key.tmapcache", "a bad voxel key"},
      {"found_huge_gaussians.tmapcache", "a Gaussian outside its voxel"},
      {"found_oversized_gaussian.tmapcache", "an oversized Gaussian"},
      {"found_voxel_count_takes_memory.tmapcache", "truncated voxel data"},
      {"matrix_huge.tmapcache", "an oversized Gaussian"},
      {"matrix_not_psd.tmapcache", "not positive semi-definite"},
      {"mean_far_from_voxel.tmapcache", "a Gaussian outside its voxel"},
  };

  // A map, its cache as the backend wrote it, and the key that cache is under.
  TempDir dir;
  const std::string map_path = (dir / "map.pcd").string();
  PointCloud map;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) {
      map.points.emplace_back(0.1f * i - 2.0f, 0.1f * j - 2.0f, 0.0f);
      map.points.emplace_back(2.0f, 0.1f * i - 2.0f, 0.05f * j);
      map.points.emplace_back(0.1f * i - 2.0f, 2.0f, 0.05f * j);
    }
  }
  ASSERT_TRUE(write_pcd(map_path, map));
  MapCacheReport report;
  ASSERT_TRUE(load_or_build_map_target(**backend, map_path, nullptr, {}, &report));
  ASSERT_TRUE(report.cache_written) << report.warning;
  const std::string cache = slurp(report.cache_path);
  std::uint64_t key_size = 0;
  std::memcpy(&key_size, cache.data() + 8, 8);
  const std::string key = cache.substr(16, key_size);
  constexpr char kMagic[8] = {'T', 'M', 'A', 'P', 'C', 'A', 'C', '2'};

  std::size_t seen = 0;
  for (const auto& [name, data] : inputs("fuzz_" + module + "_cache")) {
    SCOPED_TRACE(name);
    const std::string input_path = (dir / "input.tmapcache").string();
    spit(input_path, data);
    auto payload = read_cache_file(input_path, kMagic, "tether-map-cache/1\nfuzz\n");
    ASSERT_TRUE(payload) << payload.status().message();
    std::istringstream in(*payload);
    auto loaded = (*backend)->load_target(in);
    ASSERT_FALSE(loaded);
    EXPECT_EQ(loaded.status().message().rfind(module + ": ", 0), 0u) << loaded.status().message();
    auto it = expected.find(name);
    ASSERT_NE(it, expected.end()) << loaded.status().message();
    EXPECT_NE(loaded.status().message().find(it->second), std::string::npos) << loaded.status().message();

    // The same payload in the map's own cache file, under its real key.
    ASSERT_TRUE(write_cache_file(report.cache_path, kMagic, key, *payload));
    MapCacheReport again;
    auto target = load_or_build_map_target(**backend, map_path, nullptr, {}, &again);
    ASSERT_TRUE(target) << target.status().message();
    EXPECT_FALSE(again.loaded_from_cache);
    EXPECT_NE(again.rebuild_reason.find(report.cache_path), std::string::npos) << again.rebuild_reason;
    EXPECT_NE(again.rebuild_reason.find(it->second), std::string::npos) << again.rebuild_reason;
    EXPECT_TRUE(again.cache_written);
    ++seen;
  }
  EXPECT_GE(seen, 5u);  // the four forged cases and what each backend's fuzzer found
}

// A cache of an older framing (the magic's digit), of a machine of the other byte order (every
// size word swapped) or cut short while written is rebuilt, with the reason.
TEST_P(FuzzRegressionMapCache, OlderOtherEndianAndHalfWrittenCachesAreRebuilt) {
  const std::string module = GetParam();
  static ModuleHost host;
  auto backend = host.create_configured<RegistrationBackend>(module, Config::parse("{}"));
  ASSERT_TRUE(backend) << backend.status().message();
  TempDir dir;
  const std::string map_path = (dir / "map.pcd").string();
  PointCloud map;
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 30; ++j) {
      map.points.emplace_back(0.1f * i, 0.1f * j, 0.0f);
      map.points.emplace_back(3.0f, 0.1f * i, 0.1f * j);
    }
  }
  ASSERT_TRUE(write_pcd(map_path, map));
  MapCacheReport first;
  ASSERT_TRUE(load_or_build_map_target(**backend, map_path, nullptr, {}, &first));
  const std::string cache = slurp(first.cache_path);
  ASSERT_GT(cache.size(), 32u);

  std::string older = cache;
  older[7] = '1';
  std::string swapped = cache;
  std::uint64_t key_size = 0;
  std::memcpy(&key_size, cache.data() + 8, 8);
  std::reverse(swapped.begin() + 8, swapped.begin() + 16);
  std::reverse(swapped.begin() + 16 + static_cast<std::ptrdiff_t>(key_size),
               swapped.begin() + 24 + static_cast<std::ptrdiff_t>(key_size));
  const std::string half = cache.substr(0, cache.size() / 2);
  const std::pair<std::string, std::string> cases[] = {
      {older, "not a cache of this kind and version"}, {swapped, "truncated header"}, {half, "truncated or oversized payload"}};
  for (const auto& [bytes, reason] : cases) {
    SCOPED_TRACE(reason);
    spit(first.cache_path, bytes);
    MapCacheReport again;
    ASSERT_TRUE(load_or_build_map_target(**backend, map_path, nullptr, {}, &again));
    EXPECT_FALSE(again.loaded_from_cache);
    EXPECT_NE(again.rebuild_reason.find(reason), std::string::npos) << again.rebuild_reason;
    EXPECT_TRUE(again.cache_written);
    EXPECT_EQ(slurp(first.cache_path), cache);  // rebuilt as it was
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, FuzzRegressionMapCache, ::testing::Values("vgicp", "ndt"));

// The inputs hold a format byte (0: bbs2d's 2-D pyramid, 1: bbs4d's 3-D one), then the file.
TEST(FuzzRegression, GlobalPyramidCachesWithImpossibleLevelsAreRefused) {
  const std::map<std::string, std::string> expected = {
      {"count_wraps_to_zero.tglobal", "truncated level data"},
      {"origin_near_int_max.tglobal", "bad level origin"},
  };
  TempDir dir;
  std::size_t seen = 0;
  for (const auto& [name, data] : inputs("fuzz_global_cache")) {
    SCOPED_TRACE(name);
    const std::string path = (dir / "input.tglobal").string();
    spit(path, data.substr(1));
    const std::string key = "tether-global-cache/fuzz\n";
    Status status;
    if (data[0] % 2 == 0) {
      bnb::Pyramid<2> pyramid;
      status = global::load_pyramid<2>(path, key, pyramid);
    } else {
      bnb::Pyramid<3> pyramid;
      status = global::load_pyramid<3>(path, key, pyramid);
    }
    ASSERT_FALSE(status);
    EXPECT_EQ(status.message().rfind(path + ": ", 0), 0u) << status.message();
    auto it = expected.find(name);
    ASSERT_NE(it, expected.end()) << status.message();
    EXPECT_NE(status.message().find(it->second), std::string::npos) << status.message();
    ++seen;
  }
  EXPECT_EQ(seen, expected.size());
}

}  // namespace
}  // namespace tether
