// The distribution-to-distribution error of VGICP (paper Eq. 3) for one correspondence, with
// its exact gradient and Gauss-Newton Hessian in the right-perturbation tangent space of
// T_target_source (xi = [omega; v]).
#pragma once

#include <tether/lie.hpp>

#include <voxel_registration.hpp>

#include <Eigen/Core>

namespace tether::vgicp {

using registration::TermsAccumulator;

/// Inverse of a symmetric positive definite 3x3 matrix by its adjugate; false if singular.
template <typename Scalar>
bool inverse_spd3(const Eigen::Matrix<Scalar, 3, 3>& A, Eigen::Matrix<Scalar, 3, 3>& inv) {
  const Scalar c00 = A(1, 1) * A(2, 2) - A(1, 2) * A(1, 2);
  const Scalar c01 = A(0, 2) * A(1, 2) - A(0, 1) * A(2, 2);
  const Scalar c02 = A(0, 1) * A(1, 2) - A(0, 2) * A(1, 1);
  const Scalar det = A(0, 0) * c00 + A(0, 1) * c01 + A(0, 2) * c02;
  if (!(det > Scalar(0))) return false;
  const Scalar s = Scalar(1) / det;
  inv(0, 0) = c00 * s;
  inv(0, 1) = inv(1, 0) = c01 * s;
  inv(0, 2) = inv(2, 0) = c02 * s;
  inv(1, 1) = (A(0, 0) * A(2, 2) - A(0, 2) * A(0, 2)) * s;
  inv(1, 2) = inv(2, 1) = (A(0, 1) * A(0, 2) - A(0, 0) * A(1, 2)) * s;
  inv(2, 2) = (A(0, 0) * A(1, 1) - A(0, 1) * A(0, 1)) * s;
  return true;
}

/// Error of Eq. (3) between source Gaussian (mu_s, C_s) and target Gaussian (mu_t, C_t) at
/// T_target_source = (R, t):  e = d^T (C_t + R C_s R^T)^-1 d,  d = mu_t - (R mu_s + t).
/// With `Derivatives`, also accumulates the exact gradient (including the derivative of the
/// fused covariance with respect to rotation) and the Gauss-Newton Hessian 2 J^T M J.
///
/// Everything is computed in the source frame: with M_s = (R^T C_t R + C_s)^-1 = R^T M R and
/// a = M_s R^T d, the error is d^T M d = (R^T d)^T a, and
///   d e / d omega = 2 a x (mu_s + C_s a),   d e / d v = -2 a,
///   J_s = [skew(mu_s), -I],                 H = 2 J_s^T M_s J_s.
/// Returns false when the fused covariance is singular (the correspondence is skipped).
template <bool Derivatives>
inline bool accumulate_d2d(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& mu_s,
                           const Eigen::Matrix3d& C_s, const Eigen::Vector3d& mu_t, const Eigen::Matrix3d& C_t,
                           TermsAccumulator& acc) {
  const Eigen::Vector3d d = mu_t - (R * mu_s + t);
  const Eigen::Vector3d d_s = R.transpose() * d;
  const Eigen::Matrix3d fused = R.transpose() * C_t * R + C_s;  // C'_k + T C_k T^T, in the source frame
  Eigen::Matrix3d M;
  if (!inverse_spd3(fused, M)) return false;
  const Eigen::Vector3d a = M * d_s;
  acc.cost += d_s.dot(a);  // Eq. (3)
  if constexpr (Derivatives) {
    acc.gradient.head<3>() += 2.0 * a.cross(mu_s + C_s * a);
    acc.gradient.tail<3>() -= 2.0 * a;
    const Eigen::Matrix3d S = skew(mu_s);
    const Eigen::Matrix3d MS = M * S;
    acc.hessian.block<3, 3>(0, 0) -= 2.0 * (S * MS);
    acc.hessian.block<3, 3>(0, 3) -= 2.0 * MS.transpose();
    acc.hessian.block<3, 3>(3, 0) -= 2.0 * MS;
    acc.hessian.block<3, 3>(3, 3) += 2.0 * M;
  }
  return true;
}

}  // namespace tether::vgicp
