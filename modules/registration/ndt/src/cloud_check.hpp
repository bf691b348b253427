// Input checks that keep degenerate clouds from producing a silently wrong model.
#pragma once

#include <tether/status.hpp>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <string>
#include <vector>

namespace tether::ndt {

/// What is wrong with a cloud as a registration input, or ok. `min_points` is the fewest points
/// the caller can work with; `what` names the cloud in messages.
inline Status check_cloud(const std::vector<Eigen::Vector3f>& points, std::size_t min_points, const std::string& what) {
  if (points.empty()) return Status::error(Status::Code::kInsufficientData, what + " cloud is empty");
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      return Status::error(Status::Code::kInvalidArgument,
                           what + " point " + std::to_string(i) + " is not finite (NaN or Inf); drop such points first");
    }
  }
  if (points.size() < min_points) {
    return Status::error(Status::Code::kInsufficientData, what + " cloud has " + std::to_string(points.size()) +
                                                              " points; at least " + std::to_string(min_points) +
                                                              " are needed");
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p.cast<double>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    scatter += d * d.transpose();
  }
  scatter /= static_cast<double>(points.size());
  const Eigen::Vector3d values = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter, Eigen::EigenvaluesOnly).eigenvalues();
  if (values[2] <= 1e-12 * (1.0 + mean.squaredNorm())) {
    return Status::error(Status::Code::kDegenerate, what + " cloud: all points are identical");
  }
  if (values[1] <= 1e-8 * values[2]) return Status::error(Status::Code::kDegenerate, what + " cloud: all points are collinear");
  return Status::ok();
}

}  // namespace tether::ndt
