// The manifold of the 7-double pose block (pose_block.hpp): x = [tx ty tz qx qy qz qw],
// T_world_imu with Eigen's quaternion order. Tangent xi = [omega; v] acting on the right with
// lie.hpp's SE(3) exponential:
//   Plus(x, xi) = x * Exp(xi),      Minus(y, x) = Log(x^-1 * y).
//
// Ambient Jacobians for cost functions: a cost function over a pose block must report
// d residual / d x (7 columns, row-major). When a residual is written with tangent Jacobians
// J_tan (d residual / d xi at xi = 0), J_amb = J_tan * se3_minus_jacobian(x) is its exact
// derivative w.r.t. x (the quaternion taken as normalized), and Ceres's
// J_amb * PlusJacobian(x) gives back J_tan, since MinusJacobian(x) * PlusJacobian(x) = I.
// ambient_pose_jacobian() does exactly that product.
//
// Minus returns the shortest tangent (|omega| <= pi) whatever the signs of the two quaternions
// (q and -q are the same pose), so Plus(x, Minus(y, x)) is y or y with its quaternion negated;
// Ceres's invariants hold for y within that injectivity radius of x (y = Plus(x, d), |d_omega| < pi).
// The quaternion must have unit norm (Plus keeps it so); Minus and the helpers normalize it.
// Threading: stateless; every method may run concurrently.
#pragma once

#include <tether/factor/pose_block.hpp>
#include <tether/lie.hpp>
#include <tether/types.hpp>

#include <ceres/manifold.h>

#include <Eigen/Core>

namespace tether {

/// d Plus(x, xi) / d xi at xi = 0 (7 x 6).
Eigen::Matrix<double, 7, 6> se3_plus_jacobian(const double* x);
/// d Minus(y, x) / d y at y = x (6 x 7).
Eigen::Matrix<double, 6, 7> se3_minus_jacobian(const double* x);

/// Converts tangent Jacobians (rows x 6, columns [omega; v]) of a residual into the ambient
/// Jacobian w.r.t. the pose block `x`, written row-major (rows x 7) into `ambient`.
template <int Rows>
void ambient_pose_jacobian(const double* x, const Eigen::Matrix<double, Rows, 6>& tangent, double* ambient) {
  Eigen::Map<Eigen::Matrix<double, Rows, 7, Eigen::RowMajor>> J(ambient);
  // se3_minus_jacobian is [0, 2 G(q); R^T, 0] with G(q) = [qw I - [qv]x, -qv]: two small products.
  const Eigen::Map<const Eigen::Quaterniond> q_raw(x + 3);
  const Eigen::Quaterniond q = q_raw.normalized();
  const Matrix3 R = q.toRotationMatrix();
  Eigen::Matrix<double, 3, 4> G;
  G.leftCols<3>() = q.w() * Matrix3::Identity() - skew(Vector3(q.vec()));
  G.col(3) = -q.vec();
  J.template leftCols<3>() = tangent.template rightCols<3>() * R.transpose();
  J.template rightCols<4>() = 2.0 * tangent.template leftCols<3>() * G;
}

/// SE(3) with right perturbation, for ceres::Problem::SetManifold on pose blocks.
class Se3Manifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return PoseBlock::kSize; }
  int TangentSize() const override { return PoseBlock::kTangentSize; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool RightMultiplyByPlusJacobian(const double* x, int num_rows, const double* ambient_matrix,
                                   double* tangent_matrix) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

}  // namespace tether
