// The NDT point-to-distribution score (Magnusson 2009, Eqs. 6.8-6.9) as a non-negative cost
// for one source point and one cell, with its exact gradient and a Gauss-Newton Hessian in the
// right-perturbation tangent space of T_target_source (xi = [omega; v]).
#pragma once

#include <voxel_registration.hpp>

#include <tether/lie.hpp>

#include <Eigen/Core>

#include <cmath>

namespace tether::ndt {

/// The constants of the Gaussian-plus-uniform mixture that NDT fits to each cell.
struct ScoreConstants {
  double d1 = 0.0;  ///< (negative) scale of the score
  double d2 = 0.0;  ///< (positive) scale of the exponent
};

/// d1, d2 for cell edge `resolution` [m] and the expected fraction of outliers (Magnusson Eq. 6.8).
inline ScoreConstants score_constants(double resolution, double outlier_ratio) {
  const double c1 = 10.0 * (1.0 - outlier_ratio);
  const double c2 = outlier_ratio / (resolution * resolution * resolution);
  const double d3 = -std::log(c2);
  ScoreConstants k;
  k.d1 = -std::log(c1 + c2) - d3;
  k.d2 = -2.0 * std::log((-std::log(c1 * std::exp(-0.5) + c2) - d3) / k.d1);
  return k;
}

using registration::TermsAccumulator;

/// Adds the error of source point x (source frame) against the cell (mu, Sigma^-1) at
/// T_target_source = (R, t). With q = R x + t - mu and m = q^T Sigma^-1 q,
///   e = -d1 (1 - exp(-d2 m / 2))                (>= 0; minimizing it maximizes the NDT score)
///   de/dxi = w dm/dxi,  w = -d1 d2 / 2 exp(-d2 m / 2) > 0,
///   dm/domega = 2 x x b_s,  dm/dv = 2 b_s,      b_s = R^T Sigma^-1 q,
///   H = w 2 J^T A J,  J = [-skew(x), I],  A = R^T Sigma^-1 R   (the robust-kernel Gauss-Newton
/// approximation: positive semi-definite, exact where the kernel is linear).
inline void accumulate_p2d(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& x,
                           const Eigen::Vector3d& mu, const Eigen::Matrix3d& inv_cov, const ScoreConstants& k,
                           TermsAccumulator& acc) {
  const Eigen::Vector3d q = R * x + t - mu;
  const Eigen::Vector3d b = inv_cov * q;
  const double m = q.dot(b);
  const double ex = std::exp(-0.5 * k.d2 * m);
  acc.cost += -k.d1 * (1.0 - ex);
  const double w = -0.5 * k.d1 * k.d2 * ex;
  const Eigen::Vector3d b_s = R.transpose() * b;
  acc.gradient.head<3>() += 2.0 * w * x.cross(b_s);
  acc.gradient.tail<3>() += 2.0 * w * b_s;
  const Eigen::Matrix3d A = R.transpose() * inv_cov * R;
  const Eigen::Matrix3d S = skew(x);
  const Eigen::Matrix3d AS = A * S;
  const double w2 = 2.0 * w;
  acc.hessian.block<3, 3>(0, 0) -= w2 * (S * AS);
  acc.hessian.block<3, 3>(0, 3) -= w2 * AS.transpose();
  acc.hessian.block<3, 3>(3, 0) -= w2 * AS;
  acc.hessian.block<3, 3>(3, 3) += w2 * A;
}

}  // namespace tether::ndt
