// Se3Manifold against Ceres's own manifold invariants, and its ambient-Jacobian helper.
#include <tether/factor/se3_manifold.hpp>
#include <tether/lie.hpp>

#include <ceres/manifold_test_utils.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

namespace tether {
namespace {

using ceres::Matrix;
using ceres::Vector;
// The matchers that EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD names unqualified.
using ceres::HasCorrectMinusJacobianAt;
using ceres::HasCorrectPlusJacobianAt;
using ceres::HasCorrectRightMultiplyByPlusJacobianAt;
using ceres::MinusPlusIsIdentityAt;
using ceres::MinusPlusJacobianIsIdentityAt;
using ceres::PlusMinusIsIdentityAt;
using ceres::XMinusXIsZeroAt;
using ceres::XPlusZeroIsXAt;

Vector random_pose(std::mt19937& rng, double rotation_scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Isometry3 T = Isometry3::Identity();
  T.linear() = so3_exp(Vector3(rotation_scale * Vector3(u(rng), u(rng), u(rng)))).toRotationMatrix();
  T.translation() = 5.0 * Vector3(u(rng), u(rng), u(rng));
  Vector x(7);
  pose_to_block(T, x.data());
  return x;
}

Vector random_delta(std::mt19937& rng, double rotation_scale, double translation_scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vector delta(6);
  for (int k = 0; k < 6; ++k) delta[k] = (k < 3 ? rotation_scale : translation_scale) * u(rng);
  return delta;
}

// The invariants hold where Minus is the inverse of Plus: y in the neighbourhood of x that Plus
// reaches with |omega| < pi (so y's quaternion is in x's hemisphere).
TEST(Se3Manifold, CeresInvariantsHold) {
  const Se3Manifold manifold;
  std::mt19937 rng(3);
  constexpr double kTolerance = 1e-9;
  for (int trial = 0; trial < 50; ++trial) {
    Vector x = random_pose(rng, trial < 10 ? 0.01 : 3.0);
    if (trial % 2 == 1) x.tail<4>() = -x.tail<4>();  // either sign of the quaternion
    const Vector delta = random_delta(rng, 1.0, 3.0);
    Vector y(7);
    ASSERT_TRUE(manifold.Plus(x.data(), random_delta(rng, 1.5, 5.0).data(), y.data()));
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, kTolerance);
  }
  // Identity and a tiny delta (the Taylor branches of Exp/Log).
  Vector identity(7);
  identity << 0, 0, 0, 0, 0, 0, 1;
  Vector tiny(6);
  tiny << 1e-9, -2e-9, 3e-9, 1e-8, 0, -1e-8;
  Vector y(7);
  ASSERT_TRUE(manifold.Plus(identity.data(), random_delta(rng, 0.5, 1.0).data(), y.data()));
  EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, identity, tiny, y, kTolerance);
}

TEST(Se3Manifold, MinusIsTheShortestTangentWhateverTheQuaternionSigns) {
  const Se3Manifold manifold;
  std::mt19937 rng(4);
  const Vector x = random_pose(rng, 2.0);
  Vector same = x;
  same.tail<4>() = -same.tail<4>();  // the same pose
  Vector6 d;
  ASSERT_TRUE(manifold.Minus(same.data(), x.data(), d.data()));
  EXPECT_LT(d.norm(), 1e-12);
  const Vector delta = random_delta(rng, 1.0, 2.0);
  Vector y(7);
  ASSERT_TRUE(manifold.Plus(x.data(), delta.data(), y.data()));
  y.tail<4>() = -y.tail<4>();
  ASSERT_TRUE(manifold.Minus(y.data(), x.data(), d.data()));
  EXPECT_LT((d - delta).norm(), 1e-12);
}

TEST(Se3Manifold, PlusIsRightMultiplicationByTheExponential) {
  const Se3Manifold manifold;
  std::mt19937 rng(5);
  const Vector x = random_pose(rng, 1.0);
  Vector6 xi;
  xi << 0.3, -0.2, 0.1, 1.0, 2.0, -0.5;
  Vector out(7);
  ASSERT_TRUE(manifold.Plus(x.data(), xi.data(), out.data()));
  const Isometry3 expected = pose_from_block(x.data()) * se3_exp(xi);
  const Isometry3 actual = pose_from_block(out.data());
  EXPECT_LT((expected.matrix() - actual.matrix()).norm(), 1e-12);
  Vector6 back;
  ASSERT_TRUE(manifold.Minus(out.data(), x.data(), back.data()));
  EXPECT_LT((back - xi).norm(), 1e-12);
}

TEST(Se3Manifold, AmbientJacobianGivesTheTangentJacobianBack) {
  std::mt19937 rng(11);
  const Se3Manifold manifold;
  const Vector x = random_pose(rng, 1.2);
  const Eigen::Matrix<double, 9, 6> tangent = Eigen::Matrix<double, 9, 6>::Random();
  Eigen::Matrix<double, 9, 7, Eigen::RowMajor> ambient;
  ambient_pose_jacobian<9>(x.data(), tangent, ambient.data());
  EXPECT_LT((ambient * se3_plus_jacobian(x.data()) - tangent).norm(), 1e-12);
  // Through Ceres's own entry point too.
  Eigen::Matrix<double, 9, 6, Eigen::RowMajor> through_ceres;
  ASSERT_TRUE(manifold.RightMultiplyByPlusJacobian(x.data(), 9, ambient.data(), through_ceres.data()));
  EXPECT_LT((through_ceres - tangent).norm(), 1e-12);
  // The row-vector case.
  const Eigen::Matrix<double, 1, 6> row = tangent.row(2);
  Eigen::Matrix<double, 1, 7> ambient_row;
  ambient_pose_jacobian<1>(x.data(), row, ambient_row.data());
  EXPECT_LT((ambient_row - ambient.row(2)).norm(), 1e-15);
}

}  // namespace
}  // namespace tether
