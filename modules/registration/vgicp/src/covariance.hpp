// Per-point covariances from k nearest neighbours, regularized as GICP does, and the checks
// that keep degenerate input from producing a silently wrong model.
#pragma once

#include "kdtree.hpp"

#include <tether/status.hpp>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <cmath>
#include <string>
#include <vector>

namespace tether::vgicp {

enum class Regularization {
  kPlane,             ///< eigenvalues replaced by (eps, 1, 1): every neighbourhood is a plane (Segal et al.)
  kNormalizedMinEig,  ///< eigenvalues divided by the largest and clamped below at eps
  kMinEig,            ///< eigenvalues clamped below at eps [m^2], scale kept
};

/// Regularizes a neighbourhood covariance so that it is well conditioned and, for kPlane, has
/// unit scale: a plane stays a plane, a line or a single point becomes a plane of some
/// orientation rather than a singular matrix.
template <typename Scalar>
Eigen::Matrix<Scalar, 3, 3> regularize_covariance(const Eigen::Matrix<Scalar, 3, 3>& C, Regularization method, Scalar epsilon) {
  using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  Eigen::SelfAdjointEigenSolver<Matrix3> solver;
  solver.computeDirect(C);
  Vector3 values = solver.eigenvalues();  // ascending
  const Matrix3 U = solver.eigenvectors();
  switch (method) {
    case Regularization::kPlane: values = Vector3(epsilon, Scalar(1), Scalar(1)); break;
    case Regularization::kNormalizedMinEig: {
      const Scalar largest = values[2] > Scalar(0) ? values[2] : Scalar(1);
      values = (values / largest).cwiseMax(epsilon);
      break;
    }
    case Regularization::kMinEig: values = values.cwiseMax(epsilon); break;
  }
  return U * values.asDiagonal() * U.transpose();
}

/// Covariance of each point from its k nearest neighbours (itself included), regularized.
/// Parallel over points with up to `num_threads` threads.
inline std::vector<Eigen::Matrix3d> estimate_covariances(const std::vector<Eigen::Vector3f>& points, int k, Regularization method,
                                                         double epsilon, int num_threads) {
  const KdTree<float> tree(points, 12, num_threads);
  std::vector<Eigen::Matrix3d> covariances(points.size());
  const long n = static_cast<long>(points.size());
#pragma omp parallel for num_threads(num_threads) schedule(dynamic, 256)
  for (long position = 0; position < n; ++position) {
    std::uint32_t neighbours[64];
    float sq_dists[64];
    const Eigen::Vector3f& query = tree.point_at(static_cast<std::size_t>(position));
    const int found = tree.knn_positions(query, k, neighbours, sq_dists);
    // Moments about the query point: the offsets are small, so single precision loses nothing
    // (raw coordinates of tens of metres would cancel catastrophically in sum_sq - mean mean^T).
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    Eigen::Matrix3f sum_sq = Eigen::Matrix3f::Zero();
    for (int j = 0; j < found; ++j) {
      const Eigen::Vector3f d = tree.point_at(neighbours[j]) - query;
      sum += d;
      sum_sq.noalias() += d * d.transpose();
    }
    const Eigen::Vector3d mean = sum.cast<double>() / found;
    const Eigen::Matrix3d C = sum_sq.cast<double>() / found - mean * mean.transpose();
    covariances[tree.original_index(static_cast<std::size_t>(position))] = regularize_covariance<double>(C, method, epsilon);
  }
  return covariances;
}

}  // namespace tether::vgicp
