// The PCL side of fpfh_ransac (see features.hpp): NormalEstimationOMP, FPFHEstimationOMP and
// KdTreeFLANN, converted from and to plain Eigen/std types at the boundary.
#include "features.hpp"

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

namespace tether::global::fpfh {
namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const Points& points) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) (*cloud)[i].getVector3fMap() = points[i];
  cloud->width = static_cast<std::uint32_t>(points.size());
  cloud->height = 1;
  cloud->is_dense = true;
  return cloud;
}

unsigned threads_of(const FeatureSettings& s) { return static_cast<unsigned>(std::max(1, s.num_threads)); }

}  // namespace

Points estimate_normals(const Points& points, const FeatureSettings& s, std::vector<float>* variation) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  Points normals(points.size(), Eigen::Vector3f::Constant(nan));
  if (variation) variation->assign(points.size(), 0.0f);
  if (points.size() < 3) return normals;
  const auto cloud = to_pcl(points);
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud);
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads_of(s));
  ne.setInputCloud(cloud);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(s.normal_radius);
  pcl::PointCloud<pcl::Normal> out;
  ne.compute(out);

  // Orientation: towards the centroid of the wider neighbourhood, else up (see the header).
  const float r = static_cast<float>(s.feature_radius);
  const int n = static_cast<int>(points.size());
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads_of(s))
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3f normal = out[static_cast<std::size_t>(i)].getNormalVector3fMap();
    if (!normal.allFinite() || normal.squaredNorm() < 0.5f) continue;
    normal.normalize();
    std::vector<int> nn;
    std::vector<float> d2;
    tree->radiusSearch((*cloud)[static_cast<std::size_t>(i)], r, nn, d2);
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
    for (int j : nn) centroid += points[static_cast<std::size_t>(j)];
    if (!nn.empty()) centroid /= static_cast<float>(nn.size());
    if (variation && nn.size() >= 3) {
      Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
      for (int j : nn) {
        const Eigen::Vector3f d = points[static_cast<std::size_t>(j)] - centroid;
        cov += d * d.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> e(cov);
      const float sum = e.eigenvalues().sum();
      (*variation)[static_cast<std::size_t>(i)] = sum > 0.0f ? std::max(0.0f, e.eigenvalues()(0)) / sum : 0.0f;
    }
    const float side = normal.dot(centroid - points[static_cast<std::size_t>(i)]);
    // "In the plane": the centroid within 5 % of the radius of it.
    const bool flip = std::abs(side) > 0.05f * r ? side < 0.0f : normal.z() < 0.0f;
    normals[static_cast<std::size_t>(i)] = flip ? Eigen::Vector3f(-normal) : normal;
  }
  return normals;
}

std::vector<Descriptor> compute_descriptors(const Points& points, const Points& normals, const std::vector<int>& keypoints,
                                            const FeatureSettings& s) {
  std::vector<Descriptor> descriptors(keypoints.size());
  if (keypoints.empty()) return descriptors;
  const auto cloud = to_pcl(points);
  auto normal_cloud = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  normal_cloud->resize(normals.size());
  for (std::size_t i = 0; i < normals.size(); ++i) (*normal_cloud)[i].getNormalVector3fMap() = normals[i];
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud);
  pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe(threads_of(s));
  fe.setInputCloud(cloud);
  fe.setInputNormals(normal_cloud);
  fe.setIndices(std::make_shared<pcl::Indices>(keypoints.begin(), keypoints.end()));
  fe.setSearchMethod(tree);
  fe.setRadiusSearch(s.feature_radius);
  pcl::PointCloud<pcl::FPFHSignature33> out;
  fe.compute(out);
  for (std::size_t i = 0; i < keypoints.size() && i < out.size(); ++i) {
    std::copy(std::begin(out[i].histogram), std::end(out[i].histogram), descriptors[i].begin());
  }
  return descriptors;
}

// ---------------------------------------------------------------------------------------------

struct DescriptorIndex::Impl {
  pcl::KdTreeFLANN<pcl::FPFHSignature33> tree;
  std::vector<int> original;  ///< index in the descriptors given to build()
};

DescriptorIndex::DescriptorIndex() : impl_(std::make_unique<Impl>()) {}
DescriptorIndex::~DescriptorIndex() = default;
DescriptorIndex::DescriptorIndex(DescriptorIndex&&) noexcept = default;
DescriptorIndex& DescriptorIndex::operator=(DescriptorIndex&&) noexcept = default;

void DescriptorIndex::build(const std::vector<Descriptor>& descriptors, const std::vector<int>* subset) {
  impl_ = std::make_unique<Impl>();
  auto cloud = std::make_shared<pcl::PointCloud<pcl::FPFHSignature33>>();
  const std::size_t n = subset ? subset->size() : descriptors.size();
  cloud->resize(n);
  impl_->original.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int j = subset ? (*subset)[i] : static_cast<int>(i);
    impl_->original[i] = j;
    const Descriptor& d = descriptors[static_cast<std::size_t>(j)];
    std::copy(d.begin(), d.end(), (*cloud)[i].histogram);
  }
  if (n > 0) impl_->tree.setInputCloud(cloud);
}

std::size_t DescriptorIndex::size() const { return impl_->original.size(); }

void DescriptorIndex::knn(const Descriptor& query, int k, std::vector<int>& indices) const {
  indices.clear();
  if (impl_->original.empty() || k <= 0) return;
  pcl::FPFHSignature33 q;
  std::copy(query.begin(), query.end(), q.histogram);
  std::vector<int> nn;
  std::vector<float> d2;
  impl_->tree.nearestKSearch(q, std::min<int>(k, static_cast<int>(impl_->original.size())), nn, d2);
  for (int j : nn) indices.push_back(impl_->original[static_cast<std::size_t>(j)]);
}

struct PointIndex::Impl {
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  std::size_t size = 0;
};

PointIndex::PointIndex() : impl_(std::make_unique<Impl>()) {}
PointIndex::~PointIndex() = default;
PointIndex::PointIndex(PointIndex&&) noexcept = default;
PointIndex& PointIndex::operator=(PointIndex&&) noexcept = default;

void PointIndex::build(const Points& points) {
  impl_ = std::make_unique<Impl>();
  impl_->size = points.size();
  if (!points.empty()) impl_->tree.setInputCloud(to_pcl(points));
}

std::size_t PointIndex::size() const { return impl_->size; }

int PointIndex::nearest(const Eigen::Vector3f& query, float max_distance, float& squared_distance) const {
  if (impl_->size == 0) return -1;
  pcl::PointXYZ q;
  q.getVector3fMap() = query;
  std::vector<int> nn(1);
  std::vector<float> d2(1);
  if (impl_->tree.nearestKSearch(q, 1, nn, d2) < 1 || d2[0] > max_distance * max_distance) return -1;
  squared_distance = d2[0];
  return nn[0];
}

void PointIndex::radius(const Eigen::Vector3f& query, float r, std::vector<int>& indices) const {
  indices.clear();
  if (impl_->size == 0) return;
  pcl::PointXYZ q;
  q.getVector3fMap() = query;
  std::vector<float> d2;
  impl_->tree.radiusSearch(q, r, indices, d2);
}

}  // namespace tether::global::fpfh
