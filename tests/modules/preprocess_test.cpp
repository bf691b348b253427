// preprocess/crop and preprocess/voxel_grid.
#include "module_fixture.hpp"

#include "common/test_data.hpp"

#include <tether/io.hpp>
#include <tether/preprocessor.hpp>

#include <map>
#include <random>

namespace tether {
namespace {

using test::make_configured;

PointCloud random_cloud(std::size_t n, float extent, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-extent, extent);
  PointCloud cloud;
  for (std::size_t i = 0; i < n; ++i) {
    cloud.points.emplace_back(u(rng), u(rng), u(rng));
    cloud.times.push_back(static_cast<float>(i) * 1e-6f);
    cloud.intensities.push_back(static_cast<float>(i % 100));
    cloud.rings.push_back(static_cast<std::uint16_t>(i % 16));
  }
  return cloud;
}

TEST(Crop, RangeAndBox) {
  auto crop = make_configured<Preprocessor>("crop", "min_range: 1.0\nmax_range: 5.0\n");
  ASSERT_TRUE(crop) << crop.status().message();
  PointCloud cloud = random_cloud(20000, 8.0f, 1);
  const PointCloud original = cloud;
  ASSERT_TRUE((*crop)->process(cloud, {}));
  ASSERT_TRUE(cloud.consistent());
  std::size_t expected = 0;
  for (const auto& p : original.points) expected += p.norm() >= 1.0f && p.norm() <= 5.0f;
  EXPECT_EQ(cloud.size(), expected);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_GE(cloud.points[i].norm(), 1.0f - 1e-6f);
    EXPECT_LE(cloud.points[i].norm(), 5.0f + 1e-6f);
  }

  auto body = make_configured<Preprocessor>("crop", "box: remove_inside\nbox_min: [-1, -1, -1]\nbox_max: [1, 1, 1]\n");
  ASSERT_TRUE(body);
  PointCloud c2 = original;
  ASSERT_TRUE((*body)->process(c2, {}));
  for (const auto& p : c2.points) EXPECT_FALSE((p.array().abs() <= 1.0f).all());

  auto bad = make_configured<Preprocessor>("crop", "min_range: 5\nmax_range: 1\n");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.status().message().find("max_range: must be larger than min_range"), std::string::npos) << bad.status().message();
}

TEST(VoxelGrid, CentroidPerVoxelWithChannels) {
  auto grid = make_configured<Preprocessor>("voxel_grid", "leaf: 1.0\n");
  ASSERT_TRUE(grid) << grid.status().message();
  PointCloud cloud = random_cloud(50000, 10.0f, 2);
  const PointCloud original = cloud;
  ASSERT_TRUE((*grid)->process(cloud, {}));
  ASSERT_TRUE(cloud.consistent());

  // Reference: plain std::map by voxel.
  struct Sum {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    double t = 0, i = 0;
    int n = 0;
  };
  std::map<std::tuple<int, int, int>, Sum> reference;
  for (std::size_t k = 0; k < original.size(); ++k) {
    const auto& p = original.points[k];
    Sum& s = reference[{static_cast<int>(std::floor(p.x())), static_cast<int>(std::floor(p.y())),
                        static_cast<int>(std::floor(p.z()))}];
    s.p += p.cast<double>();
    s.t += original.times[k];
    s.i += original.intensities[k];
    ++s.n;
  }
  ASSERT_EQ(cloud.size(), reference.size());
  for (std::size_t k = 0; k < cloud.size(); ++k) {
    const auto& p = cloud.points[k];
    const auto it = reference.find(
        {static_cast<int>(std::floor(p.x())), static_cast<int>(std::floor(p.y())), static_cast<int>(std::floor(p.z()))});
    ASSERT_NE(it, reference.end());
    EXPECT_LT((p.cast<double>() - it->second.p / it->second.n).norm(), 1e-5);
    EXPECT_NEAR(cloud.times[k], it->second.t / it->second.n, 1e-6);
    EXPECT_NEAR(cloud.intensities[k], it->second.i / it->second.n, 1e-3);
  }
}

TEST(VoxelGrid, MinPointsDeterminismAndEdges) {
  auto grid = make_configured<Preprocessor>("voxel_grid", "leaf: 0.5\nmin_points: 3\n");
  ASSERT_TRUE(grid);
  PointCloud cloud;
  cloud.points = {{0.1f, 0.1f, 0.1f}, {0.2f, 0.2f, 0.2f}, {0.3f, 0.3f, 0.3f}, {5.0f, 5.0f, 5.0f}, {-0.1f, 0.1f, 0.1f}};
  ASSERT_TRUE((*grid)->process(cloud, {}));
  ASSERT_EQ(cloud.size(), 1u);  // only the voxel with 3 points survives; -0.1 falls in the next voxel
  EXPECT_LT((cloud.points[0] - Eigen::Vector3f(0.2f, 0.2f, 0.2f)).norm(), 1e-6f);

  PointCloud empty;
  EXPECT_TRUE((*grid)->process(empty, {}));
  EXPECT_TRUE(empty.empty());

  PointCloud far;
  far.points = {{1e7f, 0.0f, 0.0f}};
  const Status s = (*grid)->process(far, {});
  EXPECT_FALSE(s);
  EXPECT_NE(s.message().find("beyond the voxel grid's range"), std::string::npos);

  auto a = make_configured<Preprocessor>("voxel_grid", "leaf: 0.3\n");
  PointCloud c1 = random_cloud(10000, 5.0f, 3), c2 = c1;
  ASSERT_TRUE((*a)->process(c1, {}));
  ASSERT_TRUE((*a)->process(c2, {}));
  EXPECT_EQ(c1.points, c2.points);  // same input, same output, also when buffers are reused
}

TEST(VoxelGrid, RealOusterFrame) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("sequences/ouster_os1_128/frame_0.pcd");
  auto cloud = read_point_cloud(testing::shared_data("sequences/ouster_os1_128/frame_0.pcd"));
  ASSERT_TRUE(cloud);
  auto grid = make_configured<Preprocessor>("voxel_grid", "leaf: 0.25\n");
  ASSERT_TRUE(grid);
  const std::size_t before = cloud->size();
  ASSERT_TRUE((*grid)->process(*cloud, {}));
  EXPECT_LT(cloud->size(), before / 2);
  EXPECT_GT(cloud->size(), before / 20);
  EXPECT_TRUE(cloud->consistent());
  EXPECT_TRUE(cloud->has_rings());
}

}  // namespace
}  // namespace tether
