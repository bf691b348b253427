// ImuFactor and ImuBiasRandomWalkFactor: ambient Jacobians through Se3Manifold against finite
// differences (ours and Ceres's GradientChecker), whitening, and a small solve.
#include <tether/engine/estimator/imu_factor.hpp>
#include <tether/factor/se3_manifold.hpp>
#include <tether/lie.hpp>

#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdio>

#include "synthetic_imu.hpp"

namespace tether {
namespace {

using test::SinusoidTrajectory;

// Under AddressSanitizer Eigen switches to its own aligned allocator, so Eigen matrices that the
// (uninstrumented) Ceres library allocates inside ProbeResults cannot be freed here. The
// tangent-space check through Plus above covers the same Jacobians.
#if defined(__SANITIZE_ADDRESS__)
#define SKIP_CERES_EIGEN_HANDOFF() GTEST_SKIP() << "Eigen allocator differs from libceres's under ASan"
#else
#define SKIP_CERES_EIGEN_HANDOFF() (void)0
#endif

struct Blocks {
  std::array<double, 7> pose_i, pose_j;
  std::array<double, 3> v_i, v_j;
  std::array<double, 6> bias_i;
  std::array<double*, 5> pointers() { return {pose_i.data(), v_i.data(), bias_i.data(), pose_j.data(), v_j.data()}; }
};

Blocks blocks_of(const NavState& x_i, const ImuBias& b, const NavState& x_j) {
  Blocks k;
  pose_to_block(x_i.T_world_imu, k.pose_i.data());
  pose_to_block(x_j.T_world_imu, k.pose_j.data());
  Eigen::Map<Vector3>{k.v_i.data()} = x_i.v_world;
  Eigen::Map<Vector3>{k.v_j.data()} = x_j.v_world;
  Eigen::Map<Vector6>{k.bias_i.data()} = b.vector();
  return k;
}

const ImuBias kBiasHat{Vector3(0.05, -0.04, 0.08), Vector3(0.003, -0.002, 0.004)};

ImuPreintegration make_preintegration() {
  const SinusoidTrajectory traj;
  ImuPreintegration pre(ImuPreintegrationSettings{}, kBiasHat);
  EXPECT_TRUE(pre.integrate(traj.samples(0.0, 2.0, 200.0, 0.0013), 0.31, 0.81).is_ok());
  return pre;
}

Blocks perturbed_blocks() {
  const SinusoidTrajectory traj;
  NavState x_i = traj.state(0.31), x_j = traj.state(0.81);
  Vector6 xi_i, xi_j;
  xi_i << 0.02, -0.03, 0.01, 0.05, -0.02, 0.04;
  xi_j << -0.03, 0.02, 0.04, -0.05, 0.06, 0.02;
  x_i.T_world_imu = x_i.T_world_imu * se3_exp(xi_i);
  x_j.T_world_imu = x_j.T_world_imu * se3_exp(xi_j);
  x_i.v_world += Vector3(0.05, -0.02, 0.03);
  x_j.v_world += Vector3(-0.04, 0.03, 0.01);
  const ImuBias b{kBiasHat.acc + Vector3(0.01, -0.02, 0.01), kBiasHat.gyro + Vector3(0.001, 0.0, -0.002)};
  return blocks_of(x_i, b, x_j);
}

TEST(ImuFactor, ResidualIsTheWhitenedPreintegrationResidual) {
  const ImuPreintegration pre = make_preintegration();
  const ImuFactor factor(pre);
  Blocks k = perturbed_blocks();
  auto p = k.pointers();
  Vector9 r;
  ASSERT_TRUE(factor.Evaluate(p.data(), r.data(), nullptr));
  NavState x_i, x_j;
  x_i.T_world_imu = pose_from_block(k.pose_i.data());
  x_i.v_world = Eigen::Map<Vector3>(k.v_i.data());
  x_j.T_world_imu = pose_from_block(k.pose_j.data());
  x_j.v_world = Eigen::Map<Vector3>(k.v_j.data());
  const ImuBias b = ImuBias::from_vector(Eigen::Map<Vector6>(k.bias_i.data()));
  const Vector9 raw = pre.residual(x_i, b, x_j);
  EXPECT_LT((r - factor.sqrt_information() * raw).norm(), 1e-9 * r.norm());
  // 0.5 |r|^2 is half the Mahalanobis distance under the preintegrated covariance.
  EXPECT_NEAR(r.squaredNorm(), raw.dot(pre.covariance().inverse() * raw), 1e-6 * r.squaredNorm());
}

TEST(ImuFactor, JacobiansThroughTheManifoldMatchFiniteDifferences) {
  const ImuFactor factor(make_preintegration());
  const Se3Manifold manifold;
  Blocks k = perturbed_blocks();
  auto p = k.pointers();
  Vector9 r0;
  Eigen::Matrix<double, 9, 7, Eigen::RowMajor> J_pose_i, J_pose_j;
  Eigen::Matrix<double, 9, 3, Eigen::RowMajor> J_v_i, J_v_j;
  Eigen::Matrix<double, 9, 6, Eigen::RowMajor> J_bias_i;
  double* jacobians[5] = {J_pose_i.data(), J_v_i.data(), J_bias_i.data(), J_pose_j.data(), J_v_j.data()};
  ASSERT_TRUE(factor.Evaluate(p.data(), r0.data(), jacobians));

  const double h = 1e-6;
  // d residual / d tangent, perturbing each block through the manifold's Plus (poses) or additively.
  auto tangent_jacobian = [&](int block, int tangent_size) {
    Eigen::MatrixXd J(9, tangent_size);
    for (int c = 0; c < tangent_size; ++c) {
      Vector9 r_plus, r_minus;
      for (int s = 0; s < 2; ++s) {
        Blocks moved = k;
        auto q = moved.pointers();
        const double step = s == 0 ? h : -h;
        if (block == 0 || block == 3) {
          Vector6 delta = Vector6::Zero();
          delta[c] = step;
          const std::array<double, 7> x = block == 0 ? k.pose_i : k.pose_j;
          manifold.Plus(x.data(), delta.data(), q[block]);
        } else {
          q[block][c] += step;
        }
        factor.Evaluate(q.data(), s == 0 ? r_plus.data() : r_minus.data(), nullptr);
      }
      J.col(c) = (r_plus - r_minus) / (2.0 * h);
    }
    return J;
  };
  auto relative = [](const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return (a - b).norm() / b.norm(); };
  const double e_pose_i = relative(J_pose_i * se3_plus_jacobian(k.pose_i.data()), tangent_jacobian(0, 6));
  const double e_v_i = relative(J_v_i, tangent_jacobian(1, 3));
  const double e_bias_i = relative(J_bias_i, tangent_jacobian(2, 6));
  const double e_pose_j = relative(J_pose_j * se3_plus_jacobian(k.pose_j.data()), tangent_jacobian(3, 6));
  const double e_v_j = relative(J_v_j, tangent_jacobian(4, 3));
  std::printf(
      "IMU factor, whitened Jacobians (ambient x PlusJacobian) vs finite differences through Plus: "
      "pose_i %.1e v_i %.1e bias_i %.1e pose_j %.1e v_j %.1e\n",
      e_pose_i, e_v_i, e_bias_i, e_pose_j, e_v_j);
  for (double e : {e_pose_i, e_v_i, e_bias_i, e_pose_j, e_v_j}) EXPECT_LT(e, 1e-6);

  // The ambient Jacobian is also the plain derivative w.r.t. the 7 doubles (quaternion normalized).
  for (int block : {0, 3}) {
    Eigen::Matrix<double, 9, 7> numeric;
    for (int c = 0; c < 7; ++c) {
      Vector9 r_plus, r_minus;
      for (int s = 0; s < 2; ++s) {
        Blocks moved = k;
        auto q = moved.pointers();
        q[block][c] += s == 0 ? h : -h;
        factor.Evaluate(q.data(), s == 0 ? r_plus.data() : r_minus.data(), nullptr);
      }
      numeric.col(c) = (r_plus - r_minus) / (2.0 * h);
    }
    const Eigen::Matrix<double, 9, 7> analytic =
        block == 0 ? Eigen::Matrix<double, 9, 7>(J_pose_i) : Eigen::Matrix<double, 9, 7>(J_pose_j);
    EXPECT_LT((analytic - numeric).norm() / numeric.norm(), 1e-6) << "pose block " << block;
  }
}

TEST(ImuFactor, PassesCeresGradientChecker) {
  SKIP_CERES_EIGEN_HANDOFF();
  const ImuFactor factor(make_preintegration());
  const Se3Manifold manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&manifold, nullptr, nullptr, &manifold, nullptr};
  ceres::NumericDiffOptions options;
  ceres::GradientChecker checker(&factor, &manifolds, options);
  Blocks k = perturbed_blocks();
  auto p = k.pointers();
  ceres::GradientChecker::ProbeResults results;
  // Probe's own verdict is per entry relative and flags the zeros of the Jacobian whose finite
  // difference is 1e-14; judge each block as a whole instead.
  checker.Probe(p.data(), 1e-6, &results);
  ASSERT_TRUE(results.return_value);
  ASSERT_EQ(results.local_jacobians.size(), 5u);
  double worst = 0.0;
  for (std::size_t b = 0; b < 5; ++b) {
    const Eigen::MatrixXd& user = results.local_jacobians[b];
    const Eigen::MatrixXd& numeric = results.local_numeric_jacobians[b];
    worst = std::max(worst, (user - numeric).norm() / numeric.norm());
  }
  std::printf("IMU factor, Ceres GradientChecker (tangent space through Se3Manifold): worst block relative error %.1e\n", worst);
  EXPECT_LT(worst, 1e-7);
}

TEST(ImuBiasRandomWalkFactor, WhitensByTheRandomWalkAndPassesGradientChecker) {
  ImuNoiseSettings noise;
  noise.acc_bias_random_walk = 0.002;
  noise.gyro_bias_random_walk = 0.0003;
  const double dt = 0.25;
  const ImuBiasRandomWalkFactor factor(noise, dt);
  std::array<double, 6> b_i = {0.01, 0.02, -0.03, 0.001, -0.002, 0.003};
  std::array<double, 6> b_j = {0.012, 0.019, -0.029, 0.0012, -0.0021, 0.0028};
  double* p[2] = {b_i.data(), b_j.data()};
  Vector6 r;
  ASSERT_TRUE(factor.Evaluate(p, r.data(), nullptr));
  EXPECT_NEAR(r[0], (0.012 - 0.01) / (0.002 * std::sqrt(dt)), 1e-9);
  EXPECT_NEAR(r[5], (0.0028 - 0.003) / (0.0003 * std::sqrt(dt)), 1e-9);
  SKIP_CERES_EIGEN_HANDOFF();
  ceres::NumericDiffOptions options;
  ceres::GradientChecker checker(&factor, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), options);
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(p, 1e-7, &results)) << results.error_log;
}

TEST(ImuFactor, SolvesForTheNextStateWithCeres) {
  // Fix frame i at the truth; start frame j off and let the IMU factor pull it to the prediction.
  const SinusoidTrajectory traj;
  ImuPreintegration pre;
  ASSERT_TRUE(pre.integrate(traj.samples(0.0, 2.0, 400.0), 0.31, 0.81).is_ok());
  const NavState x_i = traj.state(0.31);
  const NavState expected = pre.predict(x_i, {});
  NavState start = traj.state(0.81);
  Vector6 xi;
  xi << 0.2, -0.1, 0.15, 0.5, -0.3, 0.4;
  start.T_world_imu = start.T_world_imu * se3_exp(xi);
  start.v_world += Vector3(0.3, -0.2, 0.1);
  Blocks k = blocks_of(x_i, {}, start);

  ceres::Problem problem;
  problem.AddResidualBlock(new ImuFactor(pre), nullptr, k.pose_i.data(), k.v_i.data(), k.bias_i.data(), k.pose_j.data(),
                           k.v_j.data());
  problem.SetManifold(k.pose_i.data(), new Se3Manifold);
  problem.SetManifold(k.pose_j.data(), new Se3Manifold);
  problem.SetParameterBlockConstant(k.pose_i.data());
  problem.SetParameterBlockConstant(k.v_i.data());
  problem.SetParameterBlockConstant(k.bias_i.data());
  ceres::Solver::Options options;
  options.max_num_iterations = 20;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  EXPECT_TRUE(summary.IsSolutionUsable());
  const Isometry3 T_j = pose_from_block(k.pose_j.data());
  EXPECT_LT(test::rotation_error(T_j.linear(), expected.T_world_imu.linear()), 1e-8);
  EXPECT_LT((T_j.translation() - expected.T_world_imu.translation()).norm(), 1e-8);
  EXPECT_LT((Eigen::Map<Vector3>(k.v_j.data()) - expected.v_world).norm(), 1e-8);
  EXPECT_LT(summary.iterations.size(), 10u);
}

TEST(SquareRootInformation, InvertsTheCovarianceAndSurvivesSingularOnes) {
  Matrix6 A = Matrix6::Random();
  const Matrix6 cov = A * A.transpose() + 0.1 * Matrix6::Identity();
  const Matrix6 L = square_root_information<6>(cov);
  EXPECT_LT((L.transpose() * L * cov - Matrix6::Identity()).norm(), 1e-9);
  Matrix6 singular = Matrix6::Zero();
  singular.diagonal() << 1, 2, 3, 0, 0, 4;
  const Matrix6 Ls = square_root_information<6>(singular);
  EXPECT_TRUE(Ls.allFinite());
  EXPECT_TRUE(square_root_information<6>(Matrix6::Zero()).isZero());
}

}  // namespace
}  // namespace tether
