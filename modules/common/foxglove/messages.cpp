#include "messages.hpp"

#include "base64.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>
#include <utility>

namespace tether::foxglove {
namespace {

Json time_json(std::uint64_t ns) { return {{"sec", ns / 1000000000ull}, {"nsec", ns % 1000000000ull}}; }

Json pose_json(const Isometry3& T) {
  const Eigen::Quaterniond q(T.rotation());
  const Vector3 t = T.translation();
  return {{"position", {{"x", t.x()}, {"y", t.y()}, {"z", t.z()}}},
          {"orientation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}};
}

/// A foxglove.PointCloud of `idx` (every point when empty) of `cloud`: float32 x, y, z (+ intensity).
Json point_cloud_json(std::uint64_t ns, const std::string& frame, const Isometry3& pose, const PointCloud& cloud,
                      const std::vector<std::size_t>* idx) {
  const bool intensity = cloud.has_intensities();
  const std::size_t stride = intensity ? 16 : 12;
  const std::size_t n = idx ? idx->size() : cloud.size();
  std::string data(n * stride, '\0');
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = idx ? (*idx)[k] : k;
    std::memcpy(&data[k * stride], cloud.points[i].data(), 12);  // x86/ARM: float32 little-endian
    if (intensity) std::memcpy(&data[k * stride + 12], &cloud.intensities[i], 4);
  }
  Json fields = Json::array({{{"name", "x"}, {"offset", 0}, {"type", 7}},
                             {{"name", "y"}, {"offset", 4}, {"type", 7}},
                             {{"name", "z"}, {"offset", 8}, {"type", 7}}});
  if (intensity) fields.push_back({{"name", "intensity"}, {"offset", 12}, {"type", 7}});
  return {{"timestamp", time_json(ns)}, {"frame_id", frame},           {"pose", pose_json(pose)},
          {"point_stride", stride},     {"fields", std::move(fields)}, {"data", base64_encode(data.data(), data.size())}};
}

/// The position's 3-sigma ellipsoid as a foxglove.SceneUpdate sphere in `frame`. The covariance's
/// translation block is in the IMU frame (the tangent acts on the right): R * Sigma * R^T in the world.
Json covariance_json(std::uint64_t ns, const std::string& frame, const Isometry3& T_world_imu, const Matrix6& covariance) {
  const Matrix3 R = T_world_imu.rotation();
  const Matrix3 sigma_world = R * covariance.bottomRightCorner<3, 3>() * R.transpose();
  const Eigen::SelfAdjointEigenSolver<Matrix3> eig(0.5 * (sigma_world + sigma_world.transpose()));
  Matrix3 axes = eig.eigenvectors();
  if (axes.determinant() < 0.0) axes.col(2) = -axes.col(2);  // a rotation, not a reflection
  Isometry3 pose = Isometry3::Identity();
  pose.linear() = axes;
  pose.translation() = T_world_imu.translation();
  const Vector3 size = 6.0 * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // diameters: 2 x 3 sigma
  Json sphere{{"pose", pose_json(pose)},
              {"size", {{"x", size.x()}, {"y", size.y()}, {"z", size.z()}}},
              {"color", {{"r", 1.0}, {"g", 0.84}, {"b", 0.04}, {"a", 0.35}}}};
  const Json none = Json::array();
  Json entity{{"timestamp", time_json(ns)},
              {"frame_id", frame},
              {"id", "position_covariance"},
              {"lifetime", {{"sec", 0}, {"nsec", 0}}},
              {"frame_locked", false},
              {"metadata", none},
              {"arrows", none},
              {"cubes", none},
              {"spheres", Json::array({std::move(sphere)})},
              {"cylinders", none},
              {"lines", none},
              {"triangles", none},
              {"texts", none},
              {"models", none}};
  return {{"deletions", none}, {"entities", Json::array({std::move(entity)})}};
}

Json status_json(std::uint64_t ns, const FrameOutput& frame) {
  Json j{{"timestamp", time_json(ns)},
         {"index", frame.index},
         {"stamp", frame.stamp},
         {"status", to_string(frame.status)},
         {"num_points", frame.num_points},
         {"inlier_share", frame.map_inlier_share},
         {"latency_ms", frame.latency_ms},
         {"dropped_scans", frame.dropped_scans},
         {"speed", frame.v_world.norm()},
         {"timings",
          {{"preprocess_ms", frame.timings.preprocess_ms},
           {"optimize_ms", frame.timings.optimize_ms},
           {"total_ms", frame.timings.total_ms}}}};
  if (frame.covariance.isZero(0.0)) {
    j["covariance"] = nullptr;
    j["position_sigma"] = nullptr;
    j["rotation_sigma_deg"] = nullptr;
  } else {
    Json c = Json::array();
    for (int r = 0; r < 6; ++r)
      for (int k = 0; k < 6; ++k) c.push_back(frame.covariance(r, k));
    j["covariance"] = std::move(c);
    const auto sigma = [&](int i) { return std::sqrt(std::max(0.0, frame.covariance(i, i))); };
    j["rotation_sigma_deg"] = {sigma(0) * 180.0 / M_PI, sigma(1) * 180.0 / M_PI, sigma(2) * 180.0 / M_PI};
    j["position_sigma"] = {sigma(3), sigma(4), sigma(5)};
  }
  return j;
}

/// Centroids of the occupied voxels of edge `leaf`, in the order the voxels are first met.
PointCloud voxel_downsample(const PointCloud& in, double leaf) {
  struct Key {
    std::int64_t x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return static_cast<std::size_t>(k.x * 73856093) ^ static_cast<std::size_t>(k.y * 19349663) ^
             static_cast<std::size_t>(k.z * 83492791);
    }
  };
  std::unordered_map<Key, std::size_t, KeyHash> index;
  std::vector<Eigen::Vector3d> sum;
  std::vector<double> intensity;
  std::vector<std::size_t> count;
  index.reserve(in.size() / 4 + 16);
  for (std::size_t i = 0; i < in.size(); ++i) {
    const Eigen::Vector3f& p = in.points[i];
    const Key key{static_cast<std::int64_t>(std::floor(static_cast<double>(p.x()) / leaf)),
                  static_cast<std::int64_t>(std::floor(static_cast<double>(p.y()) / leaf)),
                  static_cast<std::int64_t>(std::floor(static_cast<double>(p.z()) / leaf))};
    const auto [it, fresh] = index.emplace(key, sum.size());
    if (fresh) {
      sum.emplace_back(Eigen::Vector3d::Zero());
      intensity.push_back(0.0);
      count.push_back(0);
    }
    sum[it->second] += p.cast<double>();
    if (in.has_intensities()) intensity[it->second] += in.intensities[i];
    ++count[it->second];
  }
  PointCloud out;
  out.stamp = in.stamp;
  out.points.reserve(sum.size());
  for (std::size_t v = 0; v < sum.size(); ++v) {
    out.points.push_back((sum[v] / static_cast<double>(count[v])).cast<float>());
    if (in.has_intensities()) out.intensities.push_back(static_cast<float>(intensity[v] / static_cast<double>(count[v])));
  }
  return out;
}

}  // namespace

const std::array<ChannelInfo, kNumChannels>& channels() {
  static const std::array<ChannelInfo, kNumChannels> table = {{
      {"/map", "foxglove.PointCloud", schemas::kPointCloud, false},
      {"/scan", "foxglove.PointCloud", schemas::kPointCloud, true},
      {"/pose", "foxglove.PoseInFrame", schemas::kPoseInFrame, false},
      {"/trajectory", "foxglove.PosesInFrame", schemas::kPosesInFrame, true},
      {"/tf", "foxglove.FrameTransform", schemas::kFrameTransform, false},
      {"/status", "tether.Status", schemas::kStatus, false},
      {"/covariance", "foxglove.SceneUpdate", schemas::kSceneUpdate, false},
  }};
  return table;
}

std::uint64_t to_ns(double stamp) { return stamp > 0.0 ? static_cast<std::uint64_t>(std::llround(stamp * 1e9)) : 0; }

Publisher::Publisher(MessageSettings settings, Emit emit, Wanted wanted)
    : s_(std::move(settings)), emit_(std::move(emit)), wanted_(std::move(wanted)) {}

std::size_t Publisher::set_map(const PointCloudConstPtr& map) {
  if (!map) return 0;
  map_ = s_.map_leaf > 0.0 ? std::make_shared<const PointCloud>(voxel_downsample(*map, s_.map_leaf)) : map;
  return map_->size();
}

void Publisher::publish_map(std::uint64_t ns) {
  if (map_published_) return;
  map_published_ = true;
  if (!map_) return;
  emit_(kMap, ns, point_cloud_json(ns, s_.map_frame, Isometry3::Identity(), *map_, nullptr));
  map_.reset();  // the message is what is kept now
}

void Publisher::write(const FrameOutput& frame) {
  const std::uint64_t ns = to_ns(frame.stamp);
  publish_map(ns);
  const bool estimate = frame.status != TrackingStatus::kInitializing && frame.status != TrackingStatus::kNoScans;
  if (estimate) {
    const Isometry3& T = frame.T_world_imu;
    emit_(kPose, ns, Json{{"timestamp", time_json(ns)}, {"frame_id", s_.map_frame}, {"pose", pose_json(T)}});
    Json tf = pose_json(T);
    emit_(kTf, ns,
          Json{{"timestamp", time_json(ns)},
               {"parent_frame_id", s_.map_frame},
               {"child_frame_id", s_.base_frame},
               {"translation", std::move(tf["position"])},
               {"rotation", std::move(tf["orientation"])}});
    if (frame.cloud && wanted(kScan)) emit_(kScan, ns, scan_json(ns, frame));
    if (!frame.covariance.isZero(0.0)) emit_(kCovariance, ns, covariance_json(ns, s_.map_frame, T, frame.covariance));
    add_to_path(T);
    last_stamp_ = frame.stamp;
    if (wanted(kTrajectory) && (!path_published_ || frame.stamp - path_stamp_ >= s_.trajectory_period)) {
      publish_path(ns);
      path_stamp_ = frame.stamp;
    }
  }
  emit_(kStatus, ns, status_json(ns, frame));
}

void Publisher::finish() {
  publish_map(0);
  if (!path_.empty()) publish_path(to_ns(last_stamp_));
}

void Publisher::publish_path(std::uint64_t ns) {
  Json poses = Json::array();
  for (const Isometry3& T : path_) poses.push_back(pose_json(T));
  if (last_pose_valid_ && (path_.empty() || !last_pose_.isApprox(path_.back()))) poses.push_back(pose_json(last_pose_));
  emit_(kTrajectory, ns, Json{{"timestamp", time_json(ns)}, {"frame_id", s_.map_frame}, {"poses", std::move(poses)}});
  path_published_ = true;
}

void Publisher::add_to_path(const Isometry3& T) {
  last_pose_ = T;
  last_pose_valid_ = true;
  if (path_.empty() || (T.translation() - path_.back().translation()).norm() >= s_.trajectory_step) path_.push_back(T);
  if (path_.size() > 20000) {  // a long run: keep every other pose, the path's shape stays
    std::vector<Isometry3> half;
    for (std::size_t i = 0; i < path_.size(); i += 2) half.push_back(path_[i]);
    path_ = std::move(half);
  }
}

Json Publisher::scan_json(std::uint64_t ns, const FrameOutput& frame) const {
  const PointCloud& cloud = *frame.cloud;
  const std::size_t cap = static_cast<std::size_t>(s_.scan_max_points);
  if (cloud.size() <= cap) return point_cloud_json(ns, s_.map_frame, frame.T_world_imu, cloud, nullptr);
  std::vector<std::size_t> idx(cap);
  for (std::size_t k = 0; k < cap; ++k) idx[k] = k * cloud.size() / cap;
  return point_cloud_json(ns, s_.map_frame, frame.T_world_imu, cloud, &idx);
}

}  // namespace tether::foxglove
