// plugins/position_prior, the example FactorPlugin: its residuals on a fake window, its handling
// of bad measurements, and the pipeline pulled onto the truth from a wrong start by noisy fixes.
#include <tether/factor/se3_manifold.hpp>
#include <tether/factor_plugin.hpp>
#include <tether/engine/host.hpp>
#include <tether/lie.hpp>
#include <tether/engine/pipeline.hpp>
#include <tether/source.hpp>
#include <tether/testing/fake_window.hpp>
#include <tether/testing/jacobian_check.hpp>

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>

namespace tether {
namespace {

std::shared_ptr<FactorPlugin> make_plugin(const std::string& yaml) {
  ModuleHost host;
  auto info = host.find(ModuleKind::kFactor, "position_prior");
  EXPECT_TRUE(info) << info.status().message();
  auto plugin = host.create<FactorPlugin>("position_prior");
  EXPECT_TRUE(plugin) << plugin.status().message();
  if (!info || !plugin) return nullptr;
  const Status s = (*plugin)->configure(with_defaults(Config::parse(yaml), info->params), ModuleContext{});
  EXPECT_TRUE(s) << s.message();
  return *plugin;
}

using testing::FakeWindow;
WindowFrame frame_at(double stamp, const Isometry3& T) { return testing::window_frame(stamp, T); }

AuxMeasurement fix(double stamp, std::initializer_list<double> values) {
  AuxMeasurement m;
  m.stamp = stamp;
  m.kind = "position";
  m.value.resize(static_cast<Eigen::Index>(values.size()));
  Eigen::Index k = 0;
  for (double v : values) m.value(k++) = v;
  return m;
}

TEST(PositionPrior, ResidualIsTheScaledAntennaErrorOnTheNearestFrame) {
  auto plugin = make_plugin("lever_arm: [0.0, 0.5, 0.0]\nhuber: 0");
  ASSERT_TRUE(plugin);
  FakeWindow window;
  Isometry3 T = Isometry3::Identity();
  T.linear() = so3_exp(Vector3(0.0, 0.0, 0.5 * M_PI)).toRotationMatrix();  // yaw 90 deg: the lever arm points along -x
  T.translation() = Vector3(10.0, 20.0, 1.0);
  window.frames = {frame_at(0.9, Isometry3::Identity()), frame_at(1.0, T)};
  plugin->on_measurement(fix(1.01, {9.5 + 0.2, 20.0, 1.0 - 0.4, 0.1}));
  plugin->on_frame(window);
  ASSERT_EQ(window.added.size(), 1u);
  EXPECT_EQ(window.added[0].states.size(), 1u);
  EXPECT_EQ(window.added[0].states[0].frame, 1u);
  EXPECT_EQ(window.added[0].states[0].block, StateBlock::kPose);
  EXPECT_EQ(window.added[0].loss, nullptr);

  double pose[7];
  pose_to_block(T, pose);
  const double* parameters[] = {pose};
  double residual[3];
  double jacobian[21];
  double* jacobians[] = {jacobian};
  ASSERT_TRUE(window.added[0].cost->Evaluate(parameters, residual, jacobians));
  // antenna = (10, 20, 1) + R (0, 0.5, 0) = (9.5, 20, 1); measured (9.7, 20, 0.6); sigma 0.1.
  EXPECT_NEAR(residual[0], -2.0, 1e-9);
  EXPECT_NEAR(residual[1], 0.0, 1e-9);
  EXPECT_NEAR(residual[2], 4.0, 1e-9);
  // d r / d t = I / sigma.
  EXPECT_NEAR(jacobian[0 * 7 + 0], 10.0, 1e-9);
  EXPECT_NEAR(jacobian[1 * 7 + 1], 10.0, 1e-9);
  EXPECT_NEAR(jacobian[2 * 7 + 2], 10.0, 1e-9);
  // The whole Jacobian, rotation columns too (the lever arm turns with the pose), on the manifold.
  const testing::JacobianReport check = testing::check_jacobians(*window.added[0].cost, {{pose, StateBlock::kPose}});
  EXPECT_TRUE(check.ok(1e-6)) << check;
}

TEST(PositionPrior, WaitsForItsFrameAndDropsWhatMatchesNone) {
  auto plugin = make_plugin("max_time_offset: 0.02");
  ASSERT_TRUE(plugin);
  FakeWindow window;
  window.frames = {frame_at(1.0, Isometry3::Identity())};
  plugin->on_measurement(fix(1.05, {0, 0, 0}));  // between frames: matches none
  plugin->on_measurement(fix(1.2, {0, 0, 0}));   // ahead of every frame: waits
  plugin->on_frame(window);
  EXPECT_TRUE(window.added.empty());
  window.frames.push_back(frame_at(1.1, Isometry3::Identity()));
  plugin->on_frame(window);
  EXPECT_TRUE(window.added.empty());  // 1.05 is now behind the newest frame and matched nothing: dropped
  window.frames.push_back(frame_at(1.2, Isometry3::Identity()));
  plugin->on_frame(window);
  ASSERT_EQ(window.added.size(), 1u);
  EXPECT_EQ(window.added[0].states[0].frame, 2u);
  EXPECT_NE(window.added[0].loss, nullptr);  // Huber by default
}

TEST(PositionPrior, MalformedMeasurementsAreSkipped) {
  auto plugin = make_plugin("{}");
  ASSERT_TRUE(plugin);
  FakeWindow window;
  window.frames = {frame_at(1.0, Isometry3::Identity())};
  plugin->on_measurement(fix(1.0, {1.0, 2.0}));             // too short
  plugin->on_measurement(fix(1.0, {1.0, 2.0, NAN}));        // not finite
  plugin->on_measurement(fix(1.0, {1.0, 2.0, 3.0, -1.0}));  // sigma <= 0
  AuxMeasurement other = fix(1.0, {1.0, 2.0, 3.0});
  other.kind = "wheel_speed";  // not ours
  plugin->on_measurement(other);
  plugin->on_frame(window);
  EXPECT_TRUE(window.added.empty());
  plugin->on_measurement(fix(1.0, {1.0, 2.0, 3.0, 0.5, 0.5, 2.0}));  // per-axis sigma
  plugin->on_frame(window);
  EXPECT_EQ(window.added.size(), 1u);
}

// The first ground-truth pose of a simulated scenario.
Isometry3 first_reference(const std::string& scenario) {
  ModuleHost host;
  auto info = host.find(ModuleKind::kSource, "sim");
  auto source = host.create<Source>("sim");
  EXPECT_TRUE(info && source);
  if (!info || !source) return Isometry3::Identity();
  ModuleContext context;
  context.output_dir = (std::filesystem::temp_directory_path() / ("tether_plugins_ref_" + std::to_string(::getpid()))).string();
  EXPECT_TRUE(
      (*source)->configure(with_defaults(Config::parse("scenario: " + scenario + "\nduration: 2"), info->params), context));
  Event event;
  while ((*source)->next(event)) {
    if (const auto* ref = std::get_if<ReferencePose>(&event)) {
      std::filesystem::remove_all(context.output_dir);
      return ref->T_world_imu;
    }
  }
  ADD_FAILURE() << "no reference pose";
  return Isometry3::Identity();
}

Result<RunSummary> run_odometry_from_wrong_start(bool with_plugin) {
  // Start 2.5 m off the truth, in odometry mode (no map): only the fixes can tell where we are.
  const Isometry3 truth = first_reference("indoor_easy");
  const Vector3 p = truth.translation() + Vector3(2.0, -1.5, 0.0);
  const Eigen::Quaterniond q(truth.linear());
  std::ostringstream yaml;
  yaml.precision(17);
  yaml << "source: { module: sim, scenario: indoor_easy, duration: 6, position_fix_rate: " << (with_plugin ? 2 : 0)
       << ", position_fix_noise: 0.1 }\n"
       << "preprocess:\n  - { module: crop, min_range: 0.3, max_range: 6.0 }\n  - { module: voxel_grid, leaf: 0.15 }\n"
       << "registration: { module: vgicp, resolution: 0.3 }\n"
       << "estimator: { mode: odometry, window: 2.0 }\n"
       << "init: { pose: [" << p.x() << ", " << p.y() << ", " << p.z() << ", " << q.x() << ", " << q.y() << ", " << q.z() << ", "
       << q.w() << "], position_sigma: 10.0 }\n";
  if (with_plugin) yaml << "factors:\n  - { plugin: position_prior }\n";
  const Config pipeline = Config::parse(yaml.str(), std::string(TETHER_SOURCE_DIR) + "/config/test_pipeline.yaml");
  ModuleHost host;
  for (const auto& problem : check_pipeline(pipeline, host)) ADD_FAILURE() << problem.to_string();
  RunOptions options;
  options.output_dir = (std::filesystem::temp_directory_path() / ("tether_plugins_" + std::to_string(::getpid()))).string();
  auto summary = run_pipeline(pipeline, host, options);
  std::filesystem::remove_all(options.output_dir);
  return summary;
}

TEST(PositionPrior, PullsOdometryFromAWrongStartOntoTheTruth) {
  auto without = run_odometry_from_wrong_start(false);
  ASSERT_TRUE(without) << without.status().message();
  ASSERT_TRUE(without->evaluated);
  EXPECT_GT(without->ate_median, 2.0);  // odometry keeps the offset it started with

  auto with = run_odometry_from_wrong_start(true);
  ASSERT_TRUE(with) << with.status().message();
  ASSERT_TRUE(with->evaluated);
  std::printf("odometry from a start 2.5 m off: ATE median %.3f m without fixes, %.3f m (rmse %.3f) with 2 Hz fixes\n",
              without->ate_median, with->ate_median, with->ate_rmse);
  EXPECT_EQ(with->aux_measurements, 12u);  // 2 Hz for 6 s
  // Fixes of 0.1 m noise at 2 Hz: after the first second or two the estimate sits on the truth.
  EXPECT_LT(with->ate_median, 0.15);
  EXPECT_LT(with->ate_rmse, 0.6);
}

}  // namespace
}  // namespace tether
