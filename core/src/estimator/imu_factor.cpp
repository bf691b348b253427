#include <tether/engine/estimator/imu_factor.hpp>

#include <tether/factor/se3_manifold.hpp>

#include <cmath>

namespace tether {

namespace {

template <int Rows, int Cols>
using RowMap = Eigen::Map<Eigen::Matrix<double, Rows, Cols, Eigen::RowMajor>>;

}  // namespace

ImuFactor::ImuFactor(const ImuPreintegration& preintegration)
    : preintegration_(preintegration), sqrt_information_(square_root_information<9>(preintegration.covariance())) {}

bool ImuFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  NavState state_i, state_j;
  state_i.T_world_imu = pose_from_block(parameters[0]);
  state_i.v_world = Eigen::Map<const Vector3>(parameters[1]);
  const ImuBias bias_i = ImuBias::from_vector(Eigen::Map<const Vector6>(parameters[2]));
  state_j.T_world_imu = pose_from_block(parameters[3]);
  state_j.v_world = Eigen::Map<const Vector3>(parameters[4]);

  const bool want_jacobians = jacobians != nullptr;
  ImuResidualJacobians J;
  const Vector9 r = preintegration_.residual(state_i, bias_i, state_j, want_jacobians ? &J : nullptr);
  Eigen::Map<Vector9> out(residuals);
  out = sqrt_information_ * r;
  if (!out.allFinite()) return false;
  if (!want_jacobians) return true;

  const Matrix9& L = sqrt_information_;
  if (jacobians[0] != nullptr) {
    ambient_pose_jacobian<9>(parameters[0], Eigen::Matrix<double, 9, 6>(L * J.d_pose_i), jacobians[0]);
  }
  if (jacobians[1] != nullptr) RowMap<9, 3>{jacobians[1]} = L * J.d_v_i;
  if (jacobians[2] != nullptr) RowMap<9, 6>{jacobians[2]} = L * J.d_bias_i;
  if (jacobians[3] != nullptr) {
    ambient_pose_jacobian<9>(parameters[3], Eigen::Matrix<double, 9, 6>(L * J.d_pose_j), jacobians[3]);
  }
  if (jacobians[4] != nullptr) RowMap<9, 3>{jacobians[4]} = L * J.d_v_j;
  return true;
}

ImuBiasRandomWalkFactor::ImuBiasRandomWalkFactor(const ImuNoiseSettings& noise, double dt) {
  const double sqrt_dt = std::sqrt(dt);
  sqrt_information_.head<3>().setConstant(1.0 / (noise.acc_bias_random_walk * sqrt_dt));
  sqrt_information_.tail<3>().setConstant(1.0 / (noise.gyro_bias_random_walk * sqrt_dt));
}

bool ImuBiasRandomWalkFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Vector6> b_i(parameters[0]);
  const Eigen::Map<const Vector6> b_j(parameters[1]);
  Eigen::Map<Vector6> r(residuals);
  r = sqrt_information_.cwiseProduct(b_j - b_i);
  if (!r.allFinite()) return false;
  if (jacobians == nullptr) return true;
  if (jacobians[0] != nullptr) RowMap<6, 6>{jacobians[0]} = -Matrix6(sqrt_information_.asDiagonal());
  if (jacobians[1] != nullptr) RowMap<6, 6>{jacobians[1]} = Matrix6(sqrt_information_.asDiagonal());
  return true;
}

}  // namespace tether
