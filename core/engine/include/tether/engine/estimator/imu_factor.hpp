// Ceres cost functions of the IMU: the preintegrated IMU factor (paper Eq. 7) between two
// frames and the bias random walk between their biases.
//
// Parameter blocks (factor_plugin.hpp): pose = 7 doubles [t; q (x y z w)] = T_world_imu, to be
// used with Se3Manifold; velocity = 3 doubles (world) [m/s]; bias = 6 doubles [acc; gyro].
// Jacobians are ambient (w.r.t. the 7 pose doubles; see se3_manifold.hpp), so that through
// Se3Manifold's PlusJacobian they equal the tangent Jacobians of ImuPreintegration::residual.
//
// Threading: Evaluate is const and may run concurrently.
#pragma once

#include <tether/engine/estimator/imu_preintegration.hpp>

#include <ceres/sized_cost_function.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace tether {

/// A square root of the information of a covariance: L with L^T L = cov^-1 (L = C^-1 for the
/// Cholesky factor cov = C C^T). A covariance that is not positive definite has its eigenvalues
/// clamped to 1e-12 of the largest first (all zero: returns zero, the factor has no weight).
template <int N>
Eigen::Matrix<double, N, N> square_root_information(const Eigen::Matrix<double, N, N>& cov) {
  using Matrix = Eigen::Matrix<double, N, N>;
  const Eigen::LLT<Matrix> llt(cov);
  if (llt.info() == Eigen::Success) {
    Matrix L = Matrix::Identity();
    llt.matrixL().solveInPlace(L);
    if (L.allFinite()) return L;
  }
  const Eigen::SelfAdjointEigenSolver<Matrix> eigen(0.5 * (cov + cov.transpose()));
  const double max_eigenvalue = eigen.eigenvalues().maxCoeff();
  if (!(max_eigenvalue > 0.0)) return Matrix::Zero();
  const Eigen::Matrix<double, N, 1> clamped = eigen.eigenvalues().cwiseMax(1e-12 * max_eigenvalue);
  return clamped.cwiseSqrt().cwiseInverse().asDiagonal() * eigen.eigenvectors().transpose();
}

/// Preintegrated IMU factor over (pose_i 7, v_i 3, bias_i 6, pose_j 7, v_j 3): the 9-residual
/// [r_R; r_v; r_p] of ImuPreintegration::residual, whitened by the square-root information of
/// the preintegrated covariance. The bias correction is first order around the preintegration's
/// bias_hat; re-integrate (and rebuild the factor) when bias_i moves far from it.
class ImuFactor final : public ceres::SizedCostFunction<9, 7, 3, 6, 7, 3> {
 public:
  /// Copies `preintegration` (a few hundred bytes plus its stored samples). Expects
  /// delta_t() > 0 and positive noise densities; otherwise the covariance is singular and
  /// square_root_information's clamping applies (an empty preintegration gives a zero-weight factor).
  explicit ImuFactor(const ImuPreintegration& preintegration);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  const ImuPreintegration& preintegration() const { return preintegration_; }
  const Matrix9& sqrt_information() const { return sqrt_information_; }

 private:
  ImuPreintegration preintegration_;
  Matrix9 sqrt_information_;
};

/// Bias random walk between bias_i and bias_j (6, 6): r = L (b_j - b_i), with the covariance of a
/// random walk over dt: diag(acc_bias_random_walk^2 dt I3, gyro_bias_random_walk^2 dt I3).
class ImuBiasRandomWalkFactor final : public ceres::SizedCostFunction<6, 6, 6> {
 public:
  /// `dt` [s] between the two frames. Precondition: dt > 0 and positive random walks.
  ImuBiasRandomWalkFactor(const ImuNoiseSettings& noise, double dt);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  const Vector6& sqrt_information_diagonal() const { return sqrt_information_; }

 private:
  Vector6 sqrt_information_;  ///< 1 / sigma per component [acc; gyro]
};

}  // namespace tether
