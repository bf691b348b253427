// The estimator: a short simulated run end to end, and bad input on a static synthetic scene.
#include <tether/engine/estimator/estimator.hpp>
#include <tether/engine/host.hpp>
#include <tether/lie.hpp>
#include <tether/engine/pipeline.hpp>

#include <gtest/gtest.h>
#include <unistd.h>
#include <Eigen/Eigenvalues>

#include <filesystem>
#include <limits>
#include <random>

namespace tether {
namespace {

std::shared_ptr<RegistrationBackend> vgicp(double resolution) {
  ModuleHost host;
  auto info = host.find(ModuleKind::kRegistration, "vgicp");
  auto backend = host.create<RegistrationBackend>("vgicp");
  if (!info || !backend) return nullptr;
  Config params = Config::parse("resolution: " + std::to_string(resolution));
  if (!(*backend)->configure(with_defaults(params, info->params), ModuleContext{})) return nullptr;
  return *backend;
}

// Points on the walls, floor and ceiling of a 6 x 5 x 3 m room with a few boxes, around the origin.
PointCloud room(unsigned seed, std::size_t n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud cloud;
  for (std::size_t i = 0; i < n; ++i) {
    const float a = u(rng), b = u(rng);
    switch (i % 8) {
      case 0: cloud.points.emplace_back(-3.0f, -2.5f + 5 * a, -1.0f + 3 * b); break;
      case 1: cloud.points.emplace_back(3.0f, -2.5f + 5 * a, -1.0f + 3 * b); break;
      case 2: cloud.points.emplace_back(-3.0f + 6 * a, -2.5f, -1.0f + 3 * b); break;
      case 3: cloud.points.emplace_back(-3.0f + 6 * a, 2.5f, -1.0f + 3 * b); break;
      case 4: cloud.points.emplace_back(-3.0f + 6 * a, -2.5f + 5 * b, -1.0f); break;
      case 5: cloud.points.emplace_back(-3.0f + 6 * a, -2.5f + 5 * b, 2.0f); break;
      case 6: cloud.points.emplace_back(1.0f + 0.5f * a, 0.5f, -1.0f + 0.8f * b); break;
      default: cloud.points.emplace_back(-1.0f, -1.0f + 0.6f * a, -1.0f + 1.2f * b); break;
    }
  }
  // Off the voxel grid's boundaries: walls exactly on a voxel face are a pathological case.
  for (auto& p : cloud.points) p += Eigen::Vector3f(0.13f, 0.07f, 0.11f);
  return cloud;
}

class StaticScene : public ::testing::Test {
 protected:
  void SetUp() override {
    backend_ = vgicp(0.5);
    ASSERT_TRUE(backend_);
    auto map = backend_->build_target(room(1, 40000));
    ASSERT_TRUE(map) << map.status().message();
    EstimatorSettings settings;
    settings.window = 1.0;
    estimator_ = std::make_unique<Estimator>(settings, *backend_, *map);
    estimator_->set_initial_state(InitialState{});
  }
  void imu_until(double t) {
    for (; imu_t_ <= t + 1e-9; imu_t_ += 0.005) {
      ImuSample s;
      s.stamp = imu_t_;
      s.acc = Vector3(0.0, 0.0, kStandardGravity);
      estimator_->add_imu(s);
    }
  }
  Result<FrameOutput> frame(double t, std::size_t points = 3000) {
    imu_until(t + 0.01);
    PointCloud cloud = room(static_cast<unsigned>(t * 100) + 7, points);
    cloud.stamp = t;
    return estimator_->add_frame(static_cast<std::uint64_t>(std::lround(t * 10)), cloud);
  }
  std::shared_ptr<RegistrationBackend> backend_;
  std::unique_ptr<Estimator> estimator_;
  double imu_t_ = 0.0;
};

TEST_F(StaticScene, StaysPutAndMarginalizes) {
  for (int i = 0; i < 30; ++i) {
    auto out = frame(0.1 * i);
    ASSERT_TRUE(out) << out.status().message();
    EXPECT_LT(out->T_world_imu.translation().norm(), 0.03) << "frame " << i;
    EXPECT_LT(rotation_angle(out->T_world_imu), 0.01) << "frame " << i;
    EXPECT_EQ(out->status, TrackingStatus::kTrackingOnMap) << "frame " << i;
  }
  const EstimatorStats stats = estimator_->stats();
  EXPECT_GT(stats.marginalized, 15u);
  EXPECT_LE(stats.window_frames, 12u);  // 1 s at 10 Hz, bounded
}

// The reported covariance is the window's plus the unmodelled floor on every axis; the window's
// own (integrity's) is no larger than it, and without the floor the two agree.
TEST_F(StaticScene, TheReportedCovarianceCarriesTheUnmodelledFloor) {
  Result<FrameOutput> out = Status::ok();
  for (int i = 0; i < 10; ++i) out = frame(0.1 * i);
  ASSERT_TRUE(out) << out.status().message();
  const EstimatorSettings d;
  const Vector6 diag = out->covariance.diagonal();
  for (int k = 0; k < 3; ++k) EXPECT_GE(diag(k), d.unmodelled_rotation_sigma * d.unmodelled_rotation_sigma) << k;
  for (int k = 3; k < 6; ++k) EXPECT_GE(diag(k), d.unmodelled_position_sigma * d.unmodelled_position_sigma) << k;
  EXPECT_TRUE(out->covariance.isApprox(out->covariance.transpose()));
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6>(out->covariance).eigenvalues().minCoeff(), 0.0);

  EstimatorSettings bare;
  bare.window = 1.0;
  bare.unmodelled_rotation_sigma = 0.0;
  bare.unmodelled_position_sigma = 0.0;
  auto map = backend_->build_target(room(1, 40000));
  ASSERT_TRUE(map);
  estimator_ = std::make_unique<Estimator>(bare, *backend_, *map);
  estimator_->set_initial_state(InitialState{});
  imu_t_ = 0.0;
  for (int i = 0; i < 10; ++i) out = frame(0.1 * i);
  ASSERT_TRUE(out);
  const Vector6 window = out->covariance.diagonal();
  for (int k = 0; k < 6; ++k) {
    const double floor = k < 3 ? d.unmodelled_rotation_sigma : d.unmodelled_position_sigma;
    EXPECT_NEAR(diag(k), window(k) + floor * floor, 1e-3 * diag(k)) << k;
  }
}

TEST_F(StaticScene, BadInputIsHandled) {
  ASSERT_TRUE(frame(0.0));
  ASSERT_TRUE(frame(0.1));
  // A stamp going backwards is refused; the state is kept.
  PointCloud old = room(3, 1000);
  old.stamp = 0.05;
  auto refused = estimator_->add_frame(99, old);
  EXPECT_FALSE(refused);
  EXPECT_EQ(estimator_->stats().rejected_frames, 1u);
  // IMU out of order and duplicated: skipped and counted.
  ImuSample late;
  late.stamp = 0.01;
  late.acc = Vector3(0, 0, 9.8);
  estimator_->add_imu(late);
  estimator_->add_imu(late);
  EXPECT_EQ(estimator_->stats().skipped_imu, 2u);
  ImuSample broken;
  broken.stamp = 10.0;
  broken.acc = Vector3(std::nan(""), 0, 0);
  estimator_->add_imu(broken);
  EXPECT_EQ(estimator_->stats().skipped_imu, 3u);
  // An empty scan (a blackout) is bridged by the IMU and reported as degraded.
  auto blackout = frame(0.2, 0);
  ASSERT_TRUE(blackout);
  EXPECT_EQ(blackout->status, TrackingStatus::kDegraded);
  EXPECT_LT(blackout->T_world_imu.translation().norm(), 0.05);
  // An IMU gap: no samples for 2 s; the frame is still estimated from the scan.
  imu_t_ = 2.5;
  auto after_gap = frame(2.4);
  ASSERT_TRUE(after_gap);
  EXPECT_GE(estimator_->stats().imu_gaps, 1u);
  EXPECT_LT(after_gap->T_world_imu.translation().norm(), 0.05);
  EXPECT_TRUE(after_gap->T_world_imu.matrix().allFinite());
  // A scan past the end of the IMU (no coverage): the pose is held, nothing becomes NaN.
  PointCloud uncovered = room(11, 3000);
  uncovered.stamp = 3.5;
  auto held = estimator_->add_frame(35, uncovered);
  ASSERT_TRUE(held);
  EXPECT_TRUE(held->T_world_imu.matrix().allFinite());
  EXPECT_LT(held->T_world_imu.translation().norm(), 0.05);
  // Extreme values: far-away points and non-finite ones in the cloud (a broken driver). The
  // frame is either refused with a reason or estimated; the state stays finite and in place.
  imu_until(3.7);
  PointCloud extreme = room(12, 3000);
  extreme.stamp = 3.6;
  extreme.points[0] = Eigen::Vector3f(1e9f, -1e9f, 1e9f);
  extreme.points[1] = Eigen::Vector3f(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
  extreme.points[2] = Eigen::Vector3f(std::numeric_limits<float>::infinity(), 0.0f, 0.0f);
  auto after_extreme = estimator_->add_frame(36, extreme);
  if (after_extreme) {
    EXPECT_TRUE(after_extreme->T_world_imu.matrix().allFinite());
    EXPECT_LT(after_extreme->T_world_imu.translation().norm(), 0.05);
  }
  auto next = frame(3.7);
  ASSERT_TRUE(next);
  EXPECT_TRUE(next->T_world_imu.matrix().allFinite());
  EXPECT_LT(next->T_world_imu.translation().norm(), 0.05);
}

// A short piece of the simulator's indoor_easy scenario through the whole pipeline.
TEST(EstimatorPipeline, TracksTheSimulatedIndoorScenario) {
  const std::string out = (std::filesystem::temp_directory_path() / ("tether_window_" + std::to_string(::getpid()))).string();
  const std::string yaml = R"(
source: { module: sim, scenario: indoor_easy, duration: 12 }
preprocess:
  - { module: crop, min_range: 0.3, max_range: 6.0 }
  - { module: voxel_grid, leaf: 0.1 }
registration: { module: vgicp, resolution: 0.3 }
estimator: { mode: tight, window: 3.0 }
init: { from_reference: true }
)";
  const Config pipeline = Config::parse(yaml, std::string(TETHER_SOURCE_DIR) + "/config/test_pipeline.yaml");
  ModuleHost host;
  const auto problems = check_pipeline(pipeline, host);
  for (const auto& p : problems) ADD_FAILURE() << p.to_string();
  RunOptions options;
  options.output_dir = out;
  auto summary = run_pipeline(pipeline, host, options);
  ASSERT_TRUE(summary) << summary.status().message();
  EXPECT_GT(summary->frames, 100u);
  ASSERT_TRUE(summary->evaluated);
  EXPECT_LT(summary->ate_rmse, 0.15);
  EXPECT_EQ(summary->corruptions, 0u);
  EXPECT_GT(summary->marginalized_frames, 50u);
  // The covariances are not overconfident (against the truth): a consistent 6-DoF estimate has a
  // mean NEES of 6 and 99 % of poses inside chi-square's 99 % bound. (Without the unmodelled
  // floor the shipped indoor_easy had a mean of 21.) The shipped demo is held to the 0.5x-2x band.
  const ConsistencyGroup& c = summary->consistency.on_map;
  EXPECT_GT(c.poses, 100u);
  EXPECT_LT(c.mean_nees, 12.0);
  EXPECT_GT(c.inside_99, 0.9);
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace tether
