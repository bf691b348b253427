// Tests of the template plugin with tether::testing: its residual and Jacobian on a fake window,
// and its effect on a short simulated run. Copy and adapt them with the plugin.
#include <tether/factor/se3_manifold.hpp>
#include <tether/engine/host.hpp>
#include <tether/lie.hpp>
#include <tether/testing/fake_window.hpp>
#include <tether/testing/jacobian_check.hpp>
#include <tether/testing/window_fixture.hpp>

#include <gtest/gtest.h>

#include <cmath>

namespace {

using namespace tether;

std::shared_ptr<FactorPlugin> heading_prior(const std::string& yaml = "{}") {
  auto plugin = ModuleHost().create_configured<FactorPlugin>("heading_prior", Config::parse(yaml));
  EXPECT_TRUE(plugin) << plugin.status().message();
  return plugin ? *plugin : nullptr;
}

AuxMeasurement heading(double stamp, double yaw) {
  AuxMeasurement m;
  m.stamp = stamp;
  m.kind = "heading";
  m.value = Eigen::VectorXd::Constant(1, yaw);
  return m;
}

double yaw_of(const Isometry3& T) { return std::atan2(T.linear()(1, 0), T.linear()(0, 0)); }

TEST(HeadingPrior, OneResidualOnTheNearestFrameWithARightJacobian) {
  auto plugin = heading_prior("{sigma: 0.1, huber: 0}");
  ASSERT_TRUE(plugin);
  tether::testing::FakeWindow window;
  Isometry3 T = Isometry3::Identity();
  T.linear() = so3_exp(Vector3(0.1, -0.2, 0.7)).toRotationMatrix();
  window.frames = {tether::testing::window_frame(0.9, Isometry3::Identity()), tether::testing::window_frame(1.0, T)};
  plugin->on_measurement(heading(1.01, 0.5));
  plugin->on_frame(window);
  ASSERT_EQ(window.added.size(), 1u);
  EXPECT_EQ(window.added[0].states[0].frame, 1u);

  double pose[7];
  pose_to_block(T, pose);
  const double* parameters[] = {pose};
  double residual = 0.0;
  ASSERT_TRUE(window.added[0].cost->Evaluate(parameters, &residual, nullptr));
  EXPECT_NEAR(residual, (yaw_of(T) - 0.5) / 0.1, 1e-9);
  const tether::testing::JacobianReport check = tether::testing::check_jacobians(*window.added[0].cost, {{pose, StateBlock::kPose}});
  EXPECT_TRUE(check.ok(1e-6)) << check;
}

// The start's yaw is 0.1 rad off; with nothing else that knows the world's yaw (odometry, no map)
// it stays there, and the plugin's headings pull it to the truth.
std::vector<FrameOutput> run_from_a_wrong_yaw(std::shared_ptr<FactorPlugin> plugin) {
  tether::testing::WindowFixtureOptions options;
  options.map = false;
  options.start.linear() = Eigen::AngleAxisd(0.1, Vector3::UnitZ()).toRotationMatrix();
  tether::testing::WindowFixture fixture(options);
  EXPECT_TRUE(fixture.status()) << fixture.status().message();
  if (plugin) fixture.add_plugin(plugin, "heading_prior");
  for (int i = 0; i < 20; ++i) fixture.add_measurement(heading(0.1 * i, 0.0));
  std::vector<FrameOutput> out = fixture.run(20);
  EXPECT_EQ(out.size(), 20u) << fixture.last_error().message();
  return out;
}

TEST(HeadingPrior, PullsAWrongYawToTheHeadingsInAShortRun) {
  const std::vector<FrameOutput> without = run_from_a_wrong_yaw(nullptr);
  ASSERT_FALSE(without.empty());
  EXPECT_NEAR(yaw_of(without.back().T_world_imu), 0.1, 0.01);
  auto plugin = heading_prior("{sigma: 0.01}");
  ASSERT_TRUE(plugin);
  const std::vector<FrameOutput> with = run_from_a_wrong_yaw(plugin);
  ASSERT_FALSE(with.empty());
  EXPECT_NEAR(yaw_of(with.back().T_world_imu), 0.0, 0.01);
}

}  // namespace
