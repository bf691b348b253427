// SO(3) and SE(3) helpers on Eigen types. Tangent vectors of SE(3) are [omega; v] (rotation
// first), and perturbations act on the right: T * Exp(xi).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace tether {

/// The skew-symmetric matrix of v: skew(v) * w = v x w.
template <typename Scalar>
Eigen::Matrix<Scalar, 3, 3> skew(const Eigen::Matrix<Scalar, 3, 1>& v) {
  Eigen::Matrix<Scalar, 3, 3> m;
  m << Scalar(0), -v.z(), v.y(), v.z(), Scalar(0), -v.x(), -v.y(), v.x(), Scalar(0);
  return m;
}

/// Exp: so(3) -> SO(3) as a unit quaternion.
template <typename Scalar>
Eigen::Quaternion<Scalar> so3_exp(const Eigen::Matrix<Scalar, 3, 1>& omega) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const Scalar theta_sq = omega.squaredNorm();
  Scalar real, imag;
  if (theta_sq < Scalar(1e-10)) {
    // Taylor expansion: keeps the map smooth (and differentiable for Jets) at zero.
    real = Scalar(1) - theta_sq / Scalar(8);
    imag = Scalar(0.5) - theta_sq / Scalar(48);
  } else {
    const Scalar theta = sqrt(theta_sq);
    real = cos(theta / Scalar(2));
    imag = sin(theta / Scalar(2)) / theta;
  }
  Eigen::Quaternion<Scalar> q(real, imag * omega.x(), imag * omega.y(), imag * omega.z());
  return q.normalized();
}

/// Log: SO(3) -> so(3).
template <typename Scalar>
Eigen::Matrix<Scalar, 3, 1> so3_log(const Eigen::Quaternion<Scalar>& q_in) {
  using std::atan2;
  using std::sqrt;
  Eigen::Quaternion<Scalar> q = q_in;
  if (q.w() < Scalar(0)) q.coeffs() = -q.coeffs();
  const Eigen::Matrix<Scalar, 3, 1> v = q.vec();
  const Scalar n_sq = v.squaredNorm();
  if (n_sq < Scalar(1e-10)) {
    // 2 * atan(n / w) / n ~= 2 / w * (1 - n^2 / (3 w^2))
    const Scalar w = q.w();
    return (Scalar(2) / w - Scalar(2) * n_sq / (Scalar(3) * w * w * w)) * v;
  }
  const Scalar n = sqrt(n_sq);
  return (Scalar(2) * atan2(n, q.w()) / n) * v;
}

template <typename Scalar>
Eigen::Matrix<Scalar, 3, 1> so3_log(const Eigen::Matrix<Scalar, 3, 3>& R) {
  return so3_log(Eigen::Quaternion<Scalar>(R));
}

/// Right Jacobian of SO(3): Exp(phi + dphi) ~= Exp(phi) Exp(Jr(phi) dphi).
inline Eigen::Matrix3d so3_right_jacobian(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d W = skew(phi);
  if (theta < 1e-5) return Eigen::Matrix3d::Identity() - 0.5 * W + W * W / 6.0;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() - (1.0 - std::cos(theta)) / t2 * W + (theta - std::sin(theta)) / (t2 * theta) * W * W;
}

/// Inverse of the right Jacobian of SO(3).
inline Eigen::Matrix3d so3_right_jacobian_inverse(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d W = skew(phi);
  if (theta < 1e-5) return Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 12.0;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() + 0.5 * W + (1.0 / t2 - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta))) * W * W;
}

/// Exp: se(3) -> SE(3) for xi = [omega; v].
inline Eigen::Isometry3d se3_exp(const Eigen::Matrix<double, 6, 1>& xi) {
  const Eigen::Vector3d omega = xi.head<3>();
  const Eigen::Vector3d v = xi.tail<3>();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Quaterniond q = so3_exp(omega);
  T.linear() = q.toRotationMatrix();
  // V = Jl(omega) = Jr(-omega).
  T.translation() = so3_right_jacobian(-omega) * v;
  return T;
}

/// Log: SE(3) -> se(3), [omega; v].
inline Eigen::Matrix<double, 6, 1> se3_log(const Eigen::Isometry3d& T) {
  Eigen::Matrix<double, 6, 1> xi;
  const Eigen::Vector3d omega = so3_log(Eigen::Matrix3d(T.linear()));
  xi.head<3>() = omega;
  xi.tail<3>() = so3_right_jacobian_inverse(-omega) * T.translation();
  return xi;
}

/// Rotation angle of T [rad] and translation norm [m]: the usual registration error pair.
inline double rotation_angle(const Eigen::Isometry3d& T) { return so3_log(Eigen::Matrix3d(T.linear())).norm(); }

}  // namespace tether
