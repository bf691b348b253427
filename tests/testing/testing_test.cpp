// tether::testing itself: the Jacobian check tells a right Jacobian from a wrong one, the fake
// window refuses what the estimator's window refuses, and the window fixture runs the estimator
// so that a plugin's effect shows in the estimate.
#include <tether/factor/se3_manifold.hpp>
#include <tether/lie.hpp>
#include <tether/testing/fake_window.hpp>
#include <tether/testing/jacobian_check.hpp>
#include <tether/testing/window_fixture.hpp>

#include <ceres/autodiff_cost_function.h>
#include <ceres/sized_cost_function.h>

#include <gtest/gtest.h>

#include <cmath>

namespace tether::testing {
namespace {

// r = [Log(R0^T R); R0^T (t - t0)] / sigma, with its Jacobian in the ambient pose coordinates;
// `flip` negates one column of it (the kind of slip a hand-written Jacobian has).
class PosePrior final : public ceres::SizedCostFunction<6, 7> {
 public:
  PosePrior(const Isometry3& T0, bool flip) : T0_(T0), flip_(flip) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Isometry3 T = pose_from_block(parameters[0]);
    const Matrix3 dR = T0_.linear().transpose() * T.linear();
    Eigen::Map<Vector6> r(residuals);
    r.head<3>() = so3_log(Eigen::Quaterniond(dR));
    r.tail<3>() = T0_.linear().transpose() * (T.translation() - T0_.translation());
    if (jacobians && jacobians[0]) {
      Eigen::Matrix<double, 6, 6> J = Eigen::Matrix<double, 6, 6>::Zero();
      J.topLeftCorner<3, 3>() = so3_right_jacobian_inverse(r.head<3>());
      J.bottomRightCorner<3, 3>() = dR;  // d/dv of R0^T (t + R v) = R0^T R
      if (flip_) J.col(4) = -J.col(4);
      ambient_pose_jacobian<6>(parameters[0], J, jacobians[0]);
    }
    return true;
  }

 private:
  Isometry3 T0_;
  bool flip_;
};

Isometry3 some_pose() {
  Isometry3 T = Isometry3::Identity();
  T.linear() = so3_exp(Vector3(0.3, -0.2, 1.1)).toRotationMatrix();
  T.translation() = Vector3(1.0, -2.0, 0.5);
  return T;
}

TEST(JacobianCheck, ARightPoseJacobianPassesAndAWrongColumnFails) {
  double pose[7];
  pose_to_block(some_pose(), pose);
  Isometry3 T0 = some_pose();
  T0.translation() += Vector3(0.1, 0.2, -0.1);
  T0.linear() = T0.linear() * so3_exp(Vector3(0.05, 0.0, -0.1)).toRotationMatrix();

  const PosePrior right(T0, false);
  const JacobianReport good = check_jacobians(right, {{pose, StateBlock::kPose}});
  EXPECT_TRUE(good.ok(1e-6)) << good;
  ASSERT_EQ(good.blocks.size(), 1u);
  EXPECT_EQ(good.blocks[0].analytic.cols(), 6);

  const PosePrior wrong(T0, true);
  const JacobianReport bad = check_jacobians(wrong, {{pose, StateBlock::kPose}});
  EXPECT_FALSE(bad.ok(1e-3));
  ASSERT_EQ(bad.blocks.size(), 1u);
  EXPECT_GT(bad.blocks[0].max_abs_error, 0.5);
}

struct VelocityError {
  template <typename T>
  bool operator()(const T* v, T* r) const {
    r[0] = v[0] * v[1];
    r[1] = ceres::sin(v[2]);
    return true;
  }
};

TEST(JacobianCheck, VectorBlocksAndAMismatchedBlockListAreReported) {
  const ceres::AutoDiffCostFunction<VelocityError, 2, 3> cost(new VelocityError);
  double v[3] = {0.5, -2.0, 0.3};
  EXPECT_TRUE(check_jacobians(cost, {{v, StateBlock::kVelocity}}).ok(1e-7));
  const JacobianReport none = check_jacobians(cost, {});
  EXPECT_FALSE(none.ok(1.0));
  EXPECT_NE(none.error.find("1 parameter blocks, 0 given"), std::string::npos) << none.error;
  const JacobianReport not_a_pose = check_jacobians(cost, {{v, StateBlock::kPose}});
  EXPECT_NE(not_a_pose.error.find("7 expected"), std::string::npos) << not_a_pose.error;
}

TEST(FakeWindow, KeepsWhatIsValidAndRefusesWhatTheEstimatorWould) {
  FakeWindow window;
  window.frames = {window_frame(0.0, Isometry3::Identity()), window_frame(0.1, some_pose())};
  EXPECT_TRUE(window.add_residual(new PosePrior(Isometry3::Identity(), false), nullptr, {{1, StateBlock::kPose}}));
  EXPECT_FALSE(window.add_residual(new PosePrior(Isometry3::Identity(), false), nullptr, {{2, StateBlock::kPose}}));
  EXPECT_FALSE(window.add_residual(new PosePrior(Isometry3::Identity(), false), nullptr, {{0, StateBlock::kVelocity}}));
  EXPECT_EQ(window.added.size(), 1u);
  EXPECT_EQ(window.refused, 2u);
}

// A plugin of the test's own: every frame's position tied to a fixed point with sigma 1 cm.
class PositionPull final : public FactorPlugin {
 public:
  explicit PositionPull(const Vector3& p) : p_(p) {}
  Status configure(const Config&, const ModuleContext&) override { return Status::ok(); }
  void on_frame(FactorWindow& window) override {
    Isometry3 T = Isometry3::Identity();
    T.translation() = p_;
    window.add_residual(new PosePriorOnPosition(T), nullptr, {{window.num_frames() - 1, StateBlock::kPose}});
  }

 private:
  struct PosePriorOnPosition final : public ceres::SizedCostFunction<3, 7> {
    explicit PosePriorOnPosition(const Isometry3& T) : p(T.translation()) {}
    bool Evaluate(double const* const* x, double* r, double** J) const override {
      for (int k = 0; k < 3; ++k) r[k] = (x[0][k] - p(k)) / 0.01;
      if (J && J[0]) {
        Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> M(J[0]);
        M.setZero();
        M.leftCols<3>() = Matrix3::Identity() / 0.01;
      }
      return true;
    }
    Vector3 p;
  };
  Vector3 p_;
};

TEST(WindowFixture, TheMapPullsAWrongStartBackToTheTruth) {
  WindowFixtureOptions options;
  options.start.translation() = Vector3(0.06, -0.04, 0.03);
  WindowFixture fixture(options);
  ASSERT_TRUE(fixture.status()) << fixture.status().message();
  const std::vector<FrameOutput> out = fixture.run(15);
  ASSERT_EQ(out.size(), 15u) << fixture.last_error().message();
  for (const FrameOutput& o : out) {
    EXPECT_LT(o.T_world_imu.translation().norm(), 0.005) << "at " << o.stamp << " s";  // from 8 cm off
    EXPECT_EQ(o.status, TrackingStatus::kTrackingOnMap) << "at " << o.stamp << " s";
  }
  EXPECT_NEAR(fixture.stamp(), 1.4, 1e-6);
}

TEST(WindowFixture, APluginMovesTheEstimateWhereNothingElseKnowsIt) {
  WindowFixtureOptions options;
  options.map = false;  // odometry: the absolute position is the plugin's alone
  WindowFixture without(options);
  ASSERT_TRUE(without.status()) << without.status().message();
  const std::vector<FrameOutput> still = without.run(10);
  ASSERT_EQ(still.size(), 10u);
  EXPECT_LT(still.back().T_world_imu.translation().norm(), 0.05);

  WindowFixture with(options);
  with.add_plugin(std::make_shared<PositionPull>(Vector3(0.5, 0.0, 0.0)), "position_pull");
  const std::vector<FrameOutput> pulled = with.run(10);
  ASSERT_EQ(pulled.size(), 10u);
  EXPECT_NEAR(pulled.back().T_world_imu.translation().x(), 0.5, 0.05);
}

}  // namespace
}  // namespace tether::testing
