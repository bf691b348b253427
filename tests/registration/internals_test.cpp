// Unit tests of the pieces inside the registration modules: k-NN, covariance regularization,
// the voxel hash, the NDT score constants, the surface layers of a voxel.
#include <tether/registration.hpp>
#include <tether/surface_layers.hpp>
#include <tether/voxel_hash.hpp>
#include "covariance.hpp"
#include "kdtree.hpp"

#include "../../modules/registration/ndt/src/ndt_error.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace tether::vgicp {
namespace {

std::vector<Eigen::Vector3f> random_points(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> unit(-10.0f, 10.0f);
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < n; ++i) points.emplace_back(unit(rng), unit(rng), 0.1f * unit(rng));
  // Duplicates and a tight cluster, which trip up careless splits.
  for (int i = 0; i < 50; ++i) points.push_back(points[static_cast<std::size_t>(i)]);
  for (int i = 0; i < 50; ++i) points.emplace_back(1.0f, 2.0f, 3.0f + 1e-6f * i);
  return points;
}

TEST(KdTree, MatchesBruteForce) {
  const auto points = random_points(3000, 1);
  const KdTree<float> tree(points);
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> unit(-11.0f, 11.0f);
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector3f query =
        q < 100 ? points[static_cast<std::size_t>(q * 7)] : Eigen::Vector3f(unit(rng), unit(rng), unit(rng));
    for (const int k : {1, 5, 10, 20}) {
      std::uint32_t indices[64];
      float sq[64];
      ASSERT_EQ(tree.knn(query, k, indices, sq), k);
      std::vector<float> brute;
      for (const auto& p : points) brute.push_back((p - query).squaredNorm());
      std::sort(brute.begin(), brute.end());
      for (int j = 0; j < k; ++j) {
        EXPECT_FLOAT_EQ(sq[j], brute[static_cast<std::size_t>(j)]) << "k " << k << " j " << j;
        EXPECT_FLOAT_EQ((points[indices[j]] - query).squaredNorm(), sq[j]);
      }
    }
  }
}

TEST(KdTree, ParallelBuildMakesTheSameTree) {
  // Large enough that the upper subtrees are built as concurrent tasks.
  const auto points = random_points(40000, 4);
  const KdTree<float> serial(points, 12, 1);
  const KdTree<float> parallel(points, 12, 2);
  ASSERT_EQ(serial.size(), parallel.size());
  for (std::size_t i = 0; i < serial.size(); ++i) ASSERT_EQ(serial.original_index(i), parallel.original_index(i)) << i;
  std::uint32_t a[10], b[10];
  float da[10], db[10];
  for (std::size_t i = 0; i < serial.size(); i += 97) {
    ASSERT_EQ(serial.knn_positions(serial.point_at(i), 10, a, da), 10);
    ASSERT_EQ(parallel.knn_positions(parallel.point_at(i), 10, b, db), 10);
    for (int j = 0; j < 10; ++j) EXPECT_FLOAT_EQ(da[j], db[j]);
  }
}

TEST(KdTree, FewerPointsThanK) {
  const std::vector<Eigen::Vector3f> points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const KdTree<float> tree(points);
  std::uint32_t indices[64];
  float sq[64];
  EXPECT_EQ(tree.knn(Eigen::Vector3f(0.1f, 0, 0), 10, indices, sq), 3);
  EXPECT_EQ(indices[0], 0u);
  const KdTree<float> empty(std::vector<Eigen::Vector3f>{});
  EXPECT_EQ(empty.knn(Eigen::Vector3f::Zero(), 5, indices, sq), 0);
}

TEST(Covariance, PlaneRegularizationKeepsThePlane) {
  Eigen::Matrix3d C = Eigen::Vector3d(0.04, 0.01, 1e-6).asDiagonal();  // a plane with normal z
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  C = R * C * R.transpose();
  const Eigen::Matrix3d regularized = regularize_covariance<double>(C, Regularization::kPlane, 1e-3);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(regularized);
  EXPECT_NEAR(solver.eigenvalues()[0], 1e-3, 1e-12);
  EXPECT_NEAR(solver.eigenvalues()[1], 1.0, 1e-12);
  EXPECT_NEAR(solver.eigenvalues()[2], 1.0, 1e-12);
  EXPECT_NEAR(std::abs(solver.eigenvectors().col(0).dot(R.col(2))), 1.0, 1e-9);
  // A line or a point is no longer singular.
  for (const Eigen::Matrix3d& degenerate :
       {Eigen::Matrix3d(Eigen::Vector3d(1.0, 0.0, 0.0).asDiagonal()), Eigen::Matrix3d::Zero().eval()}) {
    for (const Regularization method : {Regularization::kPlane, Regularization::kNormalizedMinEig, Regularization::kMinEig}) {
      const Eigen::Matrix3d r = regularize_covariance<double>(degenerate, method, 1e-3);
      EXPECT_TRUE(r.allFinite());
      EXPECT_GT(r.determinant(), 0.0);
    }
  }
}

TEST(Covariance, EstimatesPlanesFromNeighbours) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> unit(-2.0f, 2.0f);
  std::vector<Eigen::Vector3f> plane;
  for (int i = 0; i < 2000; ++i) plane.emplace_back(unit(rng), unit(rng), 0.0f);
  for (const int threads : {1, 2}) {
    const auto covs = estimate_covariances(plane, 10, Regularization::kPlane, 1e-3, threads);
    ASSERT_EQ(covs.size(), plane.size());
    for (const auto& C : covs) EXPECT_NEAR(C(2, 2), 1e-3, 1e-6);
  }
}

TEST(Covariance, PlaneFarFromTheOriginKeepsItsNormal) {
  // A 4 m patch of a tilted plane 2 km from the origin: the moments are taken about each query,
  // so the offsets, not the coordinates, set the precision.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(-2.0f, 2.0f);
  const Eigen::Vector3f origin(1500.0f, -1200.0f, 40.0f);
  const Eigen::Vector3f u = Eigen::Vector3f(1, 0, 0.3f).normalized();
  const Eigen::Vector3f v = Eigen::Vector3f(0, 1, 0).cross(u).normalized().cross(u).normalized();
  const Eigen::Vector3d normal = u.cross(v).normalized().cast<double>();
  std::vector<Eigen::Vector3f> plane;
  for (int i = 0; i < 2000; ++i) plane.push_back(origin + unit(rng) * u + unit(rng) * v);
  const auto covs = estimate_covariances(plane, 10, Regularization::kPlane, 1e-3, 2);
  for (const auto& C : covs) EXPECT_NEAR(normal.dot(C * normal), 1e-3, 2e-3);
}

TEST(Covariance, CheckCloudNamesTheProblem) {
  std::vector<Eigen::Vector3f> points(20, Eigen::Vector3f(1, 1, 1));
  EXPECT_EQ(tether::check_registration_cloud(points, 10, "source").code(), Status::Code::kDegenerate);
  points[3] = Eigen::Vector3f(std::nanf(""), 0, 0);
  const Status nan = tether::check_registration_cloud(points, 10, "source");
  EXPECT_EQ(nan.code(), Status::Code::kInvalidArgument);
  EXPECT_NE(nan.message().find("point 3"), std::string::npos);
  EXPECT_EQ(tether::check_registration_cloud(std::vector<Eigen::Vector3f>{}, 10, "source").code(),
            Status::Code::kInsufficientData);
}

TEST(VoxelHash, KeysFloorAndRoundTrip) {
  std::uint64_t a, b, c;
  ASSERT_TRUE(voxel_key(Eigen::Vector3d(-0.01, 0.0, 0.99), 1.0, a));
  ASSERT_TRUE(voxel_key(Eigen::Vector3d(-0.99, 0.5, 0.01), 1.0, b));
  EXPECT_EQ(a, b);  // both in voxel (-1, 0, 0)
  ASSERT_TRUE(offset_voxel(a, 1, 0, 0, c));
  std::uint64_t d;
  ASSERT_TRUE(voxel_key(Eigen::Vector3d(0.5, 0.5, 0.5), 1.0, d));
  EXPECT_EQ(c, d);
  EXPECT_FALSE(voxel_key(Eigen::Vector3d(std::nan(""), 0, 0), 1.0, a));
  EXPECT_FALSE(voxel_key(Eigen::Vector3d(1e9, 0, 0), 1.0, a));

  VoxelIndex index;
  std::vector<std::uint64_t> keys;
  bool inserted = false;
  for (int i = 0; i < 5000; ++i) {
    std::uint64_t key;
    ASSERT_TRUE(pack_voxel(i % 37 - 18, i / 37 - 60, (i * 7) % 11, key));
    const std::int32_t slot = index.insert(key, static_cast<std::int32_t>(keys.size()), inserted);
    ASSERT_TRUE(inserted);
    EXPECT_EQ(slot, static_cast<std::int32_t>(keys.size()));
    keys.push_back(key);
  }
  for (std::size_t i = 0; i < keys.size(); ++i) EXPECT_EQ(index.find(keys[i]), static_cast<std::int32_t>(i));
  index.insert(keys[10], 999, inserted);
  EXPECT_FALSE(inserted);
  keys.resize(100);
  index.rebuild(keys);
  EXPECT_EQ(index.size(), 100u);
  std::uint64_t gone;
  ASSERT_TRUE(pack_voxel(5000 % 37 - 18, 5000 / 37 - 60, 0, gone));
  EXPECT_EQ(index.find(gone), -1);
}

}  // namespace
}  // namespace tether::vgicp

namespace tether::ndt {
namespace {

TEST(NdtScore, ConstantsMatchMagnusson) {
  // Resolution 1 m, outlier ratio 0.55 (PCL's defaults): d1 < 0 < d2.
  const ScoreConstants k = score_constants(1.0, 0.55);
  EXPECT_NEAR(k.d1, -std::log(5.05) + std::log(0.55), 1e-12);
  EXPECT_GT(k.d2, 0.0);
  EXPECT_LT(k.d1, 0.0);
}

}  // namespace
}  // namespace tether::ndt

namespace tether {
namespace {

// A voxel's samples on planes x = offsets[i] (normal x), plus a floor (normal z) when asked.
void planes(const std::vector<double>& offsets, bool floor, unsigned seed, std::vector<Eigen::Vector3d>& positions,
            std::vector<Eigen::Vector3d>& normals) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.005);
  positions.clear();
  normals.clear();
  for (const double x : offsets) {
    for (int i = 0; i < 60; ++i) {
      positions.emplace_back(x + noise(rng), unit(rng), 0.1 + 0.9 * unit(rng));
      normals.emplace_back(i % 2 == 0 ? 1.0 : -1.0, 0.0, 0.0);  // the sign is not known
    }
  }
  if (floor) {
    for (int i = 0; i < 80; ++i) {
      positions.emplace_back(unit(rng), unit(rng), noise(rng));
      normals.emplace_back(0.0, 0.0, 1.0);
    }
  }
}

TEST(SurfaceLayers, KeepsTheTwoFacesOfAThinWallApart) {
  std::vector<Eigen::Vector3d> positions, normals;
  std::vector<std::uint32_t> labels;
  planes({0.40, 0.50}, false, 1, positions, normals);
  ASSERT_EQ(label_surface_layers(positions, normals, SurfaceLayerSettings{}, labels), 2u);
  for (std::size_t i = 0; i < 120; ++i) EXPECT_EQ(labels[i], labels[i < 60 ? 0 : 60]) << i;
  EXPECT_NE(labels[0], labels[60]);
  // With a floor in the same voxel: the floor is a surface of its own.
  planes({0.40, 0.60}, true, 2, positions, normals);
  ASSERT_EQ(label_surface_layers(positions, normals, SurfaceLayerSettings{}, labels), 3u);
  EXPECT_NE(labels[0], labels[60]);
  EXPECT_NE(labels[0], labels[150]);
  EXPECT_NE(labels[60], labels[150]);
}

TEST(SurfaceLayers, LeavesSingleSurfacesAndCornersWhole) {
  std::vector<Eigen::Vector3d> positions, normals;
  std::vector<std::uint32_t> labels;
  planes({0.5}, false, 3, positions, normals);
  EXPECT_EQ(label_surface_layers(positions, normals, SurfaceLayerSettings{}, labels), 1u);
  planes({0.5}, true, 4, positions, normals);  // a wall standing on the floor
  EXPECT_EQ(label_surface_layers(positions, normals, SurfaceLayerSettings{}, labels), 1u);
  // Faces closer than the gap are one surface; a gap of 0 turns splitting off.
  planes({0.50, 0.53}, false, 5, positions, normals);
  EXPECT_EQ(label_surface_layers(positions, normals, SurfaceLayerSettings{}, labels), 1u);
  planes({0.40, 0.60}, false, 6, positions, normals);
  SurfaceLayerSettings off;
  off.min_gap = 0.0;
  EXPECT_EQ(label_surface_layers(positions, normals, off, labels), 1u);
  EXPECT_TRUE(std::all_of(labels.begin(), labels.end(), [](std::uint32_t l) { return l == 0; }));
}

TEST(SurfaceLayers, StrayPointsJoinASurfaceAndUnknownNormalsTheNearest) {
  std::vector<Eigen::Vector3d> positions, normals;
  std::vector<std::uint32_t> labels;
  planes({0.40, 0.60}, false, 7, positions, normals);
  positions.emplace_back(0.9, 0.5, 0.5);  // too few to be a layer: joins the nearer face
  normals.emplace_back(1.0, 0.0, 0.0);
  positions.emplace_back(0.41, 0.5, 0.5);  // no normal: takes the label of its nearest sample
  normals.emplace_back(0.0, 0.0, 0.0);
  ASSERT_EQ(label_surface_layers(positions, normals, SurfaceLayerSettings{}, labels), 2u);
  EXPECT_EQ(labels[120], labels[60]);
  EXPECT_EQ(labels[121], labels[0]);
}

TEST(SurfaceLayers, ThinScatterNeedsNoSplit) {
  const Eigen::Matrix3d flat = Eigen::Vector3d(0.1, 0.1, 1e-5).asDiagonal();
  const Eigen::Matrix3d thick = Eigen::Vector3d(0.1, 0.1, 0.0025).asDiagonal();  // two faces 0.1 m apart
  EXPECT_FALSE(may_hold_layers(flat, SurfaceLayerSettings{}));
  EXPECT_TRUE(may_hold_layers(thick, SurfaceLayerSettings{}));
}

}  // namespace
}  // namespace tether
