#include <tether/factor/se3_manifold.hpp>

#include <tether/lie.hpp>

namespace tether {

namespace {

using RowMatrixX7 = Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor>;
using RowMatrixX6 = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;

Eigen::Quaterniond quaternion_of(const double* x) { return Eigen::Map<const Eigen::Quaterniond>(x + 3).normalized(); }

// d (q * [w/2; 1]) / d w: the quaternion columns of PlusJacobian without the 1/2.
Eigen::Matrix<double, 4, 3> quaternion_plus_block(const Eigen::Quaterniond& q) {
  Eigen::Matrix<double, 4, 3> Q;
  Q.topRows<3>() = q.w() * Matrix3::Identity() + skew(Vector3(q.vec()));
  Q.row(3) = -q.vec().transpose();
  return Q;
}

}  // namespace

Eigen::Matrix<double, 7, 6> se3_plus_jacobian(const double* x) {
  const Eigen::Quaterniond q = quaternion_of(x);
  Eigen::Matrix<double, 7, 6> P = Eigen::Matrix<double, 7, 6>::Zero();
  P.block<3, 3>(0, 3) = q.toRotationMatrix();
  P.block<4, 3>(3, 0) = 0.5 * quaternion_plus_block(q);
  return P;
}

Eigen::Matrix<double, 6, 7> se3_minus_jacobian(const double* x) {
  const Eigen::Quaterniond q = quaternion_of(x);
  Eigen::Matrix<double, 6, 7> M = Eigen::Matrix<double, 6, 7>::Zero();
  M.block<3, 3>(0, 3) = 2.0 * (q.w() * Matrix3::Identity() - skew(Vector3(q.vec())));
  M.block<3, 1>(0, 6) = -2.0 * q.vec();
  M.block<3, 3>(3, 0) = q.toRotationMatrix().transpose();
  return M;
}

bool Se3Manifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  // Quaternion product rather than a matrix round trip: keeps the sign of q, so Plus is
  // continuous in the ambient coordinates.
  const Eigen::Quaterniond q = quaternion_of(x);
  const Eigen::Map<const Vector3> omega(delta);
  const Eigen::Map<const Vector3> v(delta + 3);
  Eigen::Map<Vector3>{x_plus_delta} = Eigen::Map<const Vector3>(x) + q * (so3_right_jacobian(-omega) * v);
  Eigen::Map<Eigen::Quaterniond>{x_plus_delta + 3} = (q * so3_exp(Vector3(omega))).normalized();
  return true;
}

bool Se3Manifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>>{jacobian} = se3_plus_jacobian(x);
  return true;
}

bool Se3Manifold::RightMultiplyByPlusJacobian(const double* x, int num_rows, const double* ambient_matrix,
                                              double* tangent_matrix) const {
  if (num_rows == 0) return true;
  const Eigen::Quaterniond q = quaternion_of(x);
  const Eigen::Map<const RowMatrixX7> A(ambient_matrix, num_rows, 7);
  Eigen::Map<RowMatrixX6> T(tangent_matrix, num_rows, 6);
  T.leftCols<3>() = 0.5 * A.rightCols<4>() * quaternion_plus_block(q);
  T.rightCols<3>() = A.leftCols<3>() * q.toRotationMatrix();
  return true;
}

bool Se3Manifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  Eigen::Map<Vector6>{y_minus_x} = se3_log(pose_from_block(x).inverse() * pose_from_block(y));
  return true;
}

bool Se3Manifold::MinusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>>{jacobian} = se3_minus_jacobian(x);
  return true;
}

}  // namespace tether
