// Gravity and IMU-state estimation: Eq. (11), accelerometer units, an exact synthetic problem,
// the simulator's scenarios with the sensor moving (tilted, upside down, in g), and bad input.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <ostream>
#include <random>
#include <tether/config.hpp>
#include <tether/engine/estimator/gravity_init.hpp>
#include <tether/engine/host.hpp>
#include <tether/lie.hpp>
#include <tether/params.hpp>
#include <tether/preprocessor.hpp>

#include "scenario.hpp"
#include "simulator.hpp"
#include "synthetic_imu.hpp"

namespace tether {
namespace {

constexpr double kDeg = M_PI / 180.0;

double angle_deg(const Vector3& a, const Vector3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg; }

Matrix3 yaw_removed(const Matrix3& R) {
  return Eigen::AngleAxisd(-std::atan2(R(1, 0), R(0, 0)), Vector3::UnitZ()).toRotationMatrix() * R;
}

// ---------------------------------------------------------------------------------------------
// Eq. (11) and the accelerometer units.

TEST(GravityInitRotation, AlignsTheMeanAccelerationWithUp) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const Vector3 mu = Vector3(n(rng), n(rng), n(rng)).normalized();
    const Matrix3 R = rotation_aligning(mu);
    EXPECT_LT((R * mu - Vector3::UnitZ()).norm(), 1e-12);
    EXPECT_LT((R.transpose() * R - Matrix3::Identity()).norm(), 1e-12);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  }
  // Upside down and nearly so: Eq. (11) divides 0 by 0 there.
  for (const Vector3& mu : {Vector3(0, 0, -1), Vector3(1e-9, 0, -1).normalized(), Vector3(0, 1e-6, -1).normalized()}) {
    const Matrix3 R = rotation_aligning(mu);
    EXPECT_LT((R * mu - Vector3::UnitZ()).norm(), 1e-9);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  }
  EXPECT_LT((rotation_aligning(Vector3::UnitZ()) - Matrix3::Identity()).norm(), 1e-15);
}

TEST(GravityInitUnits, DetectsMetresPerSecondSquaredAndG) {
  const test::SinusoidTrajectory trajectory;
  std::vector<ImuSample> samples = trajectory.samples(0.0, 2.0, 200.0);
  auto scale = detect_accelerometer_scale(samples);
  ASSERT_TRUE(scale) << scale.status().message();
  EXPECT_EQ(*scale, 1.0);
  for (ImuSample& s : samples) s.acc /= kStandardGravity;
  scale = detect_accelerometer_scale(samples);
  ASSERT_TRUE(scale) << scale.status().message();
  EXPECT_EQ(*scale, kStandardGravity);
  // Upside down, in g.
  for (ImuSample& s : samples) s.acc = -s.acc;
  scale = detect_accelerometer_scale(samples);
  ASSERT_TRUE(scale);
  EXPECT_EQ(*scale, kStandardGravity);
}

TEST(GravityInitUnits, RefusesWhatFitsNeither) {
  std::vector<ImuSample> samples = test::constant_samples(0.0, 1.0, 100.0, Vector3(0.0, 0.0, 4.0), Vector3::Zero());
  auto scale = detect_accelerometer_scale(samples);
  ASSERT_FALSE(scale);
  EXPECT_EQ(scale.status().code(), Status::Code::kInvalidArgument);
  EXPECT_NE(scale.status().message().find("fits neither"), std::string::npos) << scale.status().message();
  EXPECT_NE(scale.status().message().find("4"), std::string::npos);
  EXPECT_EQ(detect_accelerometer_scale({}).status().code(), Status::Code::kInsufficientData);
  samples[3].acc.x() = std::nan("");
  EXPECT_EQ(detect_accelerometer_scale(samples).status().code(), Status::Code::kInvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// Exact odometry: a backend that registers by point index (closed-form Umeyama), on points that
// are fixed world landmarks seen from the true pose, so the odometry is the true trajectory.

class IndexedPoints final : public SourceModel {
 public:
  std::size_t size() const override { return points.size(); }
  std::vector<Vector3> points;
};

class IndexedTarget final : public IncrementalTarget {
 public:
  std::size_t size() const override { return points.size(); }
  Status insert(const SourceModel& source, const Isometry3& T) override {
    if (!points.empty()) return Status::ok();  // the first frame defines the landmarks
    for (const Vector3& p : static_cast<const IndexedPoints&>(source).points) points.push_back(T * p);
    return Status::ok();
  }
  void evict_older_than(std::uint64_t) override {}
  std::vector<Vector3> points;
};

class ExactBackend final : public RegistrationBackend {
 public:
  Status configure(const Config&, const ModuleContext&) override { return Status::ok(); }
  Result<std::shared_ptr<const SourceModel>> build_source(const PointCloud& cloud) const override {
    auto source = std::make_shared<IndexedPoints>();
    for (const auto& p : cloud.points) source->points.push_back(p.cast<double>());
    return std::shared_ptr<const SourceModel>(source);
  }
  Result<std::shared_ptr<const TargetModel>> build_target(const PointCloud&) const override {
    return Status::error(Status::Code::kUnsupported, "exact backend");
  }
  Result<std::shared_ptr<const TargetModel>> build_target(const SourceModel&) const override {
    return Status::error(Status::Code::kUnsupported, "exact backend");
  }
  Result<std::shared_ptr<IncrementalTarget>> create_incremental_target() const override {
    return std::shared_ptr<IncrementalTarget>(std::make_shared<IndexedTarget>());
  }
  Status evaluate(const TargetModel&, const SourceModel&, const Isometry3&, RegistrationTerms&) const override {
    return Status::error(Status::Code::kUnsupported, "exact backend");
  }
  Result<AlignResult> align(const TargetModel& target, const SourceModel& source, const Isometry3&,
                            const AlignSettings&) const override {
    const auto& dst = static_cast<const IndexedTarget&>(target).points;
    const auto& src = static_cast<const IndexedPoints&>(source).points;
    Eigen::Matrix3Xd a(3, src.size()), b(3, dst.size());
    for (std::size_t i = 0; i < src.size(); ++i) {
      a.col(static_cast<Eigen::Index>(i)) = src[i];
      b.col(static_cast<Eigen::Index>(i)) = dst[i];
    }
    AlignResult result;
    result.T_target_source.matrix() = Eigen::umeyama(a, b, false);
    result.terms.inliers = result.terms.num_points = src.size();
    result.converged = true;
    return result;
  }
  std::string target_fingerprint() const override { return "exact"; }
};

std::vector<Vector3> landmarks() {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  std::vector<Vector3> out(200);
  for (Vector3& p : out) p = Vector3(u(rng), u(rng), u(rng));
  return out;
}

PointCloud seen_from(const Isometry3& T_world_imu, const std::vector<Vector3>& world, double stamp) {
  PointCloud cloud;
  cloud.stamp = stamp;
  const Isometry3 T_imu_world = T_world_imu.inverse();
  for (const Vector3& p : world) cloud.points.push_back((T_imu_world * p).cast<float>());
  return cloud;
}

TEST(GravityInitSynthetic, RecoversGravityVelocityAndBiasExactly) {
  const test::SinusoidTrajectory trajectory;  // rolls, pitches and turns: every bias is observable
  const ImuBias bias{Vector3(0.08, -0.05, 0.12), Vector3(0.004, -0.003, 0.002)};
  const std::vector<Vector3> world = landmarks();
  ExactBackend backend;
  GravityInitSettings settings;
  settings.min_points = 10;
  // The odometry is exact and the IMU noise-free: tight factors, no pull from the bias prior.
  settings.relative_rotation_sigma = 1e-5;
  settings.relative_translation_sigma = 1e-5;
  settings.imu.acc_noise = 1e-3;
  settings.imu.gyro_noise = 1e-4;
  settings.acc_bias_sigma = 10.0;
  settings.gyro_bias_sigma = 1.0;
  GravityInitializer init(settings, backend);
  // 1 kHz: the preintegration's discretization error is far below the tolerances.
  const std::vector<ImuSample> imu = trajectory.samples(0.95, 3.1, 1000.0, 0.0, bias);
  std::size_t next_imu = 0;
  const double t0 = 1.0;
  for (int k = 0; k <= 20; ++k) {
    const double t = t0 + 0.1 * k;
    while (next_imu < imu.size() && imu[next_imu].stamp <= t + 1e-9) init.add_imu(imu[next_imu++]);
    ASSERT_TRUE(init.add_frame(seen_from(trajectory.state(t).T_world_imu, world, t)));
    EXPECT_EQ(init.ready(), k == 20) << k;
  }
  while (next_imu < imu.size()) init.add_imu(imu[next_imu++]);
  auto result = init.estimate();
  ASSERT_TRUE(result) << result.status().message();

  const double t_last = t0 + 2.0;
  const NavState truth = trajectory.state(t_last);
  const Matrix3 R_true = yaw_removed(truth.T_world_imu.linear());
  const Vector3 v_true = R_true * truth.T_world_imu.linear().transpose() * truth.v_world;
  EXPECT_EQ(result->frames, 21u);
  EXPECT_DOUBLE_EQ(result->stamp, t_last);
  EXPECT_EQ(result->acc_scale, 1.0);
  const double gravity_error = angle_deg(result->gravity_imu, truth.T_world_imu.linear().transpose() * Vector3(0, 0, -1));
  EXPECT_LT(gravity_error, 1e-3);
  EXPECT_LT(test::rotation_error(result->T_world_imu.linear(), R_true) / kDeg, 1e-3);  // yaw 0 as documented
  EXPECT_LT(result->T_world_imu.translation().norm(), 1e-12);
  EXPECT_LT((result->v_world - v_true).norm(), 1e-4);
  EXPECT_LT((result->bias.acc - bias.acc).norm(), 1e-4);
  EXPECT_LT((result->bias.gyro - bias.gyro).norm(), 1e-5);
  // The trajectory: every frame in the same frame as the last one.
  ASSERT_EQ(result->trajectory.size(), 21u);
  const Isometry3 T_true_last = truth.T_world_imu;
  for (int k = 0; k <= 20; ++k) {
    const double t = t0 + 0.1 * k;
    const Isometry3 expected_rel = T_true_last.inverse() * trajectory.state(t).T_world_imu;
    const Isometry3 got_rel = result->T_world_imu.inverse() * result->trajectory[static_cast<std::size_t>(k)].T_world_imu;
    EXPECT_LT((expected_rel.translation() - got_rel.translation()).norm(), 1e-5) << k;
    EXPECT_NEAR(result->trajectory[static_cast<std::size_t>(k)].stamp, t, 1e-12);
  }
  EXPECT_GT(result->gravity_correction_deg, 0.5);  // the mean acceleration alone is off while moving
  std::printf(
      "synthetic: gravity error %.2e deg, |dv| %.2e m/s, |d b_a| %.2e m/s^2, |d b_g| %.2e rad/s, "
      "Eq. (11) guess off by %.2f deg, %d iterations, IMU rms %.3f\n",
      gravity_error, (result->v_world - v_true).norm(), (result->bias.acc - bias.acc).norm(),
      (result->bias.gyro - bias.gyro).norm(), result->gravity_correction_deg, result->iterations, result->imu_residual_rms);
}

// ---------------------------------------------------------------------------------------------
// Bad input, on the exact backend.

class GravityInitBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    settings_.min_points = 10;
    init_ = std::make_unique<GravityInitializer>(settings_, backend_);
  }
  void frames(double t_begin, double t_end, bool with_imu = true, double imu_gap_from = 1e9, double imu_gap_to = 0.0) {
    const std::vector<ImuSample> imu = trajectory_.samples(t_begin - 0.05, t_end + 0.05, 200.0);
    std::size_t next = 0;
    for (double t = t_begin; t <= t_end + 1e-9; t += 0.1) {
      for (; with_imu && next < imu.size() && imu[next].stamp <= t + 1e-9; ++next)
        if (imu[next].stamp < imu_gap_from || imu[next].stamp > imu_gap_to) init_->add_imu(imu[next]);
      last_status_ = init_->add_frame(seen_from(trajectory_.state(t).T_world_imu, world_, t));
    }
    for (; with_imu && next < imu.size(); ++next) init_->add_imu(imu[next]);
  }
  test::SinusoidTrajectory trajectory_;
  std::vector<Vector3> world_ = landmarks();
  ExactBackend backend_;
  GravityInitSettings settings_;
  std::unique_ptr<GravityInitializer> init_;
  Status last_status_;
};

TEST_F(GravityInitBadInput, TooFewFrames) {
  auto result = init_->estimate();
  ASSERT_FALSE(result);
  EXPECT_EQ(result.status().code(), Status::Code::kInsufficientData);
  frames(1.0, 1.9);
  EXPECT_FALSE(init_->ready());
  result = init_->estimate();
  ASSERT_FALSE(result);
  EXPECT_EQ(result.status().code(), Status::Code::kInsufficientData);
  EXPECT_NE(result.status().message().find("window needs 2.000 s"), std::string::npos) << result.status().message();
  frames(2.0, 3.0);
  EXPECT_TRUE(init_->ready());
  EXPECT_TRUE(init_->estimate());
}

// Real stamps are not multiples of the frame period: a 10 Hz sensor on a Unix clock, each stamp
// up to 3 ms early or late. The window is ready with its 21st frame, and then at every frame, as
// with exact stamps (with a microsecond tolerance it was ready only when the jitter fell right).
TEST(GravityInitStamps, ReadyOnAJitteredClockOnceTheWindowIsCovered) {
  const test::SinusoidTrajectory trajectory;
  const std::vector<Vector3> world = landmarks();
  ExactBackend backend;
  GravityInitSettings settings;
  settings.min_points = 10;
  GravityInitializer init(settings, backend);
  const double epoch = 1.7e9;  // the samples keep the trajectory's time; only the frames' stamps carry the clock
  const std::vector<ImuSample> imu = trajectory.samples(0.9, 4.1, 200.0);
  std::size_t next = 0;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.003, 0.003);
  int first_ready = -1, not_ready_after = 0;
  for (int k = 0; k <= 30; ++k) {
    const double t = 1.0 + 0.1 * k + jitter(rng);
    for (; next < imu.size() && imu[next].stamp <= t + 0.02; ++next) {
      ImuSample sample = imu[next];
      sample.stamp += epoch;
      init.add_imu(sample);
    }
    PointCloud frame = seen_from(trajectory.state(t).T_world_imu, world, t);
    frame.stamp += epoch;
    ASSERT_TRUE(init.add_frame(frame));
    if (init.ready() && first_ready < 0) first_ready = k;
    if (first_ready >= 0 && !init.ready()) ++not_ready_after;
  }
  EXPECT_EQ(first_ready, 20) << init.not_ready_reason();
  EXPECT_EQ(not_ready_after, 0);
}

TEST_F(GravityInitBadInput, GivenGravityMustBeADirection) {
  EXPECT_EQ(init_->estimate_given_gravity(Vector3(0, 0, -1), 0.002).status().code(), Status::Code::kInsufficientData);
  frames(1.0, 3.0);
  ASSERT_TRUE(init_->ready());
  EXPECT_EQ(init_->estimate_given_gravity(Vector3::Zero(), 0.002).status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(init_->estimate_given_gravity(Vector3(0, 0, -1), 0.0).status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(init_->estimate_given_gravity(Vector3(0, 0, NAN), 0.002).status().code(), Status::Code::kInvalidArgument);
  auto own = init_->estimate();
  ASSERT_TRUE(own) << own.status().message();
  auto given = init_->estimate_given_gravity(2.0 * own->gravity_imu, 0.002);  // normalized here
  ASSERT_TRUE(given) << given.status().message();
  EXPECT_LT(angle_deg(given->gravity_imu, own->gravity_imu), 1e-3);
}

TEST_F(GravityInitBadInput, NoImu) {
  frames(1.0, 3.0, false);
  EXPECT_FALSE(init_->ready());
  auto result = init_->estimate();
  ASSERT_FALSE(result);
  EXPECT_EQ(result.status().code(), Status::Code::kInsufficientData);
  EXPECT_NE(result.status().message().find("no IMU"), std::string::npos) << result.status().message();
}

TEST_F(GravityInitBadInput, ImuGap) {
  frames(1.0, 3.0, true, 1.52, 1.71);
  EXPECT_TRUE(init_->ready());
  auto result = init_->estimate();
  ASSERT_FALSE(result);
  EXPECT_EQ(result.status().code(), Status::Code::kInsufficientData);
  EXPECT_NE(result.status().message().find("IMU gap"), std::string::npos) << result.status().message();
  // Once the gap has left the window, it works again.
  frames(3.1, 3.8);
  auto later = init_->estimate();
  EXPECT_TRUE(later) << later.status().message();
}

TEST_F(GravityInitBadInput, ImuOutOfOrderAndFramesGoingBack) {
  ImuSample s;
  s.stamp = 1.0;
  s.acc = Vector3(0, 0, 9.8);
  init_->add_imu(s);
  init_->add_imu(s);
  s.stamp = 2.0;
  s.acc.x() = std::nan("");
  init_->add_imu(s);
  EXPECT_EQ(init_->skipped_imu(), 2u);
  frames(1.0, 1.2);
  auto refused = init_->add_frame(seen_from(Isometry3::Identity(), world_, 1.1));
  EXPECT_EQ(refused.code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(init_->num_frames(), 3u);
}

TEST_F(GravityInitBadInput, EmptyFrameRestartsTheWindow) {
  frames(1.0, 3.0);
  EXPECT_TRUE(init_->ready());
  PointCloud empty;
  empty.stamp = 3.1;
  EXPECT_EQ(init_->add_frame(empty).code(), Status::Code::kInsufficientData);
  EXPECT_FALSE(init_->ready());
  EXPECT_EQ(init_->num_frames(), 0u);
  EXPECT_EQ(init_->odometry_restarts(), 1u);
  frames(3.2, 4.7);
  EXPECT_FALSE(init_->ready());
  frames(4.8, 5.2);
  EXPECT_TRUE(init_->ready());
  EXPECT_TRUE(init_->estimate());
}

TEST_F(GravityInitBadInput, AccelerometerOfNoKnownUnit) {
  settings_.min_points = 10;
  // The same data with the accelerometer scaled by 0.4: neither m/s^2 nor g.
  const std::vector<ImuSample> imu = trajectory_.samples(0.95, 3.05, 200.0);
  for (ImuSample s : imu) {
    s.acc *= 0.4;
    init_->add_imu(s);
  }
  for (int k = 0; k <= 20; ++k) {
    const double t = 1.0 + 0.1 * k;
    ASSERT_TRUE(init_->add_frame(seen_from(trajectory_.state(t).T_world_imu, world_, t)));
  }
  auto result = init_->estimate();
  ASSERT_FALSE(result);
  EXPECT_EQ(result.status().code(), Status::Code::kInvalidArgument);
  EXPECT_NE(result.status().message().find("fits neither"), std::string::npos) << result.status().message();
}

// ---------------------------------------------------------------------------------------------
// The simulator: real registration (vgicp through the module host) on simulated scans.

template <typename Interface>
std::shared_ptr<Interface> make_module(const std::string& name, const std::string& yaml) {
  ModuleHost host;
  auto info = host.find(KindOf<Interface>::value, name);
  auto object = host.create<Interface>(name);
  if (!info || !object) {
    ADD_FAILURE() << name << ": " << (info ? object.status().message() : info.status().message());
    return nullptr;
  }
  ModuleContext context;
  context.instance_name = name;
  context.num_threads = 2;
  const Status status = (*object)->configure(with_defaults(Config::parse(yaml, "test.yaml"), info->params), context);
  if (!status) {
    ADD_FAILURE() << name << ": " << status.message();
    return nullptr;
  }
  return *object;
}

/// One simulated scenario with the pipeline's preprocessing (as config/*.yaml sets it up).
struct SimScenario {
  std::unique_ptr<sim::Simulator> sim;
  std::shared_ptr<RegistrationBackend> backend;
  std::vector<std::shared_ptr<Preprocessor>> chain;
};

/// What a run may change in the scenario's file.
struct ScenarioChange {
  std::uint64_t seed = 0;      ///< 0: the file's (another seed: other IMU and scan noise, same route)
  bool zero_acc_bias = false;  ///< no accelerometer bias (its random walk stays)

  std::string key() const { return std::to_string(seed) + (zero_acc_bias ? "z" : ""); }
};

SimScenario& scenario(const std::string& name, const ScenarioChange& change = {}) {
  static std::map<std::string, SimScenario> cache;
  auto it = cache.find(name + "/" + change.key());
  if (it != cache.end()) return it->second;
  SimScenario& s = cache[name + "/" + change.key()];
  sim::Scenario spec =
      sim::parse_scenario(Config::load_file(std::string(TETHER_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml"));
  if (change.seed != 0) spec.seed = change.seed;
  if (change.zero_acc_bias) spec.imu.acc_bias.setZero();
  auto sim = sim::Simulator::create(spec, 2);
  EXPECT_TRUE(sim) << sim.status().message();
  if (sim) s.sim = std::move(sim.value());
  const bool indoor = spec.world.type == "indoor";
  s.backend = make_module<RegistrationBackend>("vgicp", indoor ? "resolution: 0.3" : "resolution: 1.0");
  s.chain.push_back(
      make_module<Preprocessor>("crop", indoor ? "{min_range: 0.3, max_range: 6.0}" : "{min_range: 1.0, max_range: 40.0}"));
  s.chain.push_back(make_module<Preprocessor>("voxel_grid", indoor ? "leaf: 0.08" : "leaf: 0.25"));
  return s;
}

/// How the IMU is mounted and what it reports, against the simulated IMU.
struct Mounting {
  Matrix3 R_imu_tilted = Matrix3::Identity();  ///< the tested IMU frame in the simulated one
  double acc_unit = 1.0;                       ///< reported acc = true acc / acc_unit (g: 9.80665)
};

struct SimOutcome {
  GravityInitResult result;
  double gravity_error_deg = 0.0;
  double velocity_error = 0.0;  ///< [m/s]
  double mean_speed = 0.0;      ///< [m/s] ground truth over the window
  double max_rate = 0.0;        ///< [rad/s] ground truth over the window
  Vector3 acc_bias_error = Vector3::Zero(), gyro_bias_error = Vector3::Zero();
  double tilt_deg = 0.0;  ///< of the tested IMU frame from level at the last frame
  double total_ms = 0.0;
  double span_rotation_deg = 0.0;                          ///< first-to-last relative pose of the estimate against the truth
  double span_translation = 0.0;                           ///< [m]
  double odom_rotation_deg = 0.0, odom_translation = 0.0;  ///< the same for the raw odometry
  // With the true gravity direction of the last frame given (when run_sim is asked to).
  double given_gravity_error_deg = -1.0;
  Vector3 given_acc_bias_error = Vector3::Zero();
};

/// Feeds frames and IMU in stamp order from `start` [s after the scenario start] for 2 s and
/// estimates. Points: lidar -> IMU (T_imu_lidar, as pipeline.cpp), crop, voxel grid.
/// `given_sigma` > 0: estimate_given_gravity() with the true gravity direction too.
Result<SimOutcome> run_sim(const std::string& name, double start, const Mounting& mounting = {},
                           GravityInitSettings settings = {}, double given_sigma = 0.0, const ScenarioChange& change = {}) {
  SimScenario& s = scenario(name, change);
  if (!s.sim || !s.backend || s.chain.size() != 2 || !s.chain[0] || !s.chain[1]) {
    return Status::error(Status::Code::kInternal, "setup failed");
  }
  const sim::Simulator& sim = *s.sim;
  const double rate = sim.scenario().sensor.rate;
  const std::size_t k0 = static_cast<std::size_t>(std::lround(start * rate));
  const std::size_t k1 = k0 + static_cast<std::size_t>(std::lround(settings.window * rate));
  const Matrix3 R_t = mounting.R_imu_tilted;
  const Isometry3 T_imu_lidar = sim.scenario().T_imu_lidar;
  // The IMU's data sheet, as the pipeline's estimator.imu would give it.
  settings.imu.acc_noise = sim.scenario().imu.acc_noise;
  settings.imu.gyro_noise = sim.scenario().imu.gyro_noise;

  GravityInitializer init(settings, *s.backend);
  sim::ImuGenerator generator(sim.scenario(), sim.trajectory());
  const double t_begin = static_cast<double>(sim.scan_offset_ns(k0)) * 1e-9 - 0.5;
  std::size_t j = 0;
  const auto feed_imu_until = [&](double t_rel) {
    for (; static_cast<double>(sim.imu_offset_ns(j)) * 1e-9 <= t_rel; ++j) {
      const double t = static_cast<double>(sim.imu_offset_ns(j)) * 1e-9;
      ImuSample sample = generator.next(t, sim.stamp(sim.imu_offset_ns(j)));  // sequential: the bias walks
      if (t < t_begin) continue;
      sample.acc = R_t.transpose() * sample.acc / mounting.acc_unit;
      sample.gyro = R_t.transpose() * sample.gyro;
      init.add_imu(sample);
    }
  };
  SimOutcome out;
  double busy_ms = 0.0;
  for (std::size_t k = k0; k <= k1; ++k) {
    const double t_rel = static_cast<double>(sim.scan_offset_ns(k)) * 1e-9;
    feed_imu_until(t_rel);
    PointCloud cloud;
    sim.make_scan(k, cloud);
    const auto t0 = std::chrono::steady_clock::now();
    for (auto& p : cloud.points) p = (R_t.transpose() * (T_imu_lidar * p.cast<double>())).cast<float>();
    for (auto& stage : s.chain) {
      if (Status status = stage->process(cloud, PreprocessContext{}); !status) return status;
    }
    if (Status status = init.add_frame(cloud); !status) return status;
    busy_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const sim::Kinematics kin = sim.trajectory().kinematics(t_rel);
    out.mean_speed += kin.v_world.norm() / static_cast<double>(k1 - k0 + 1);
    out.max_rate = std::max(out.max_rate, kin.omega_imu.norm());
  }
  const double t_last = static_cast<double>(sim.scan_offset_ns(k1)) * 1e-9;
  feed_imu_until(t_last + 1.0 / rate + 0.01);
  if (!init.ready()) return Status::error(Status::Code::kInternal, "not ready after the window");
  const auto t0 = std::chrono::steady_clock::now();
  auto result = init.estimate();
  busy_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!result) return result.status();
  out.result = *result;
  out.total_ms = busy_ms;

  const sim::Kinematics kin = sim.trajectory().kinematics(t_last);
  const Matrix3 R_true = kin.q_world_imu.toRotationMatrix() * R_t;
  out.gravity_error_deg = angle_deg(result->gravity_imu, R_true.transpose() * Vector3(0, 0, -1));
  out.tilt_deg = angle_deg(R_true.transpose() * Vector3::UnitZ(), Vector3::UnitZ());
  const Vector3 v_true = yaw_removed(R_true) * R_true.transpose() * kin.v_world;
  out.velocity_error = (result->v_world - v_true).norm();
  {
    const Isometry3 T_first_last_est = result->trajectory.front().T_world_imu.inverse() * result->trajectory.back().T_world_imu;
    const auto pose_true = [&](std::size_t k) {
      const sim::Kinematics kk = sim.trajectory().kinematics(static_cast<double>(sim.scan_offset_ns(k)) * 1e-9);
      Isometry3 T = Isometry3::Identity();
      T.linear() = kk.q_world_imu.toRotationMatrix() * R_t;
      T.translation() = kk.p_world;
      return T;
    };
    const Isometry3 T_first_last_true = pose_true(k0).inverse() * pose_true(k1);
    const Isometry3 E = T_first_last_true.inverse() * T_first_last_est;
    out.span_rotation_deg = rotation_angle(E) / kDeg;
    out.span_translation = E.translation().norm();
    const Isometry3 O =
        T_first_last_true.inverse() * (result->odometry.front().T_world_imu.inverse() * result->odometry.back().T_world_imu);
    out.odom_rotation_deg = rotation_angle(O) / kDeg;
    out.odom_translation = O.translation().norm();
  }
  out.acc_bias_error = result->bias.acc - R_t.transpose() * sim.scenario().imu.acc_bias;
  out.gyro_bias_error = result->bias.gyro - R_t.transpose() * sim.scenario().imu.gyro_bias;
  if (given_sigma > 0.0) {
    const Vector3 gravity_true = R_true.transpose() * Vector3(0, 0, -1);
    auto given = init.estimate_given_gravity(gravity_true, given_sigma);
    if (!given) return given.status();
    out.given_gravity_error_deg = angle_deg(given->gravity_imu, gravity_true);
    out.given_acc_bias_error = given->bias.acc - R_t.transpose() * sim.scenario().imu.acc_bias;
  }
  return out;
}

void print(const std::string& what, const SimOutcome& o) {
  std::printf(
      "%-34s gravity %.3f deg (tilt %.1f deg), |v| err %.3f m/s (speed %.2f m/s, max rate %.2f rad/s), "
      "b_a err [%.3f %.3f %.3f], b_g err [%.4f %.4f %.4f], Eq.(11) off %.2f deg, %zu frames (%zu degenerate), %d it, "
      "odometry %.0f ms, batch %.0f ms, total %.0f ms; span err %.3f deg %.3f m (odometry %.3f deg %.3f m), rms imu "
      "%.2f rp %.2f\n",
      what.c_str(), o.gravity_error_deg, o.tilt_deg, o.velocity_error, o.mean_speed, o.max_rate, o.acc_bias_error.x(),
      o.acc_bias_error.y(), o.acc_bias_error.z(), o.gyro_bias_error.x(), o.gyro_bias_error.y(), o.gyro_bias_error.z(),
      o.result.gravity_correction_deg, o.result.frames, o.result.degenerate_frames, o.result.iterations, o.result.odometry_ms,
      o.result.optimization_ms, o.total_ms, o.span_rotation_deg, o.span_translation, o.odom_rotation_deg, o.odom_translation,
      o.result.imu_residual_rms, o.result.relative_pose_residual_rms);
}

struct SimCase {
  std::string scenario;
  double start;           ///< [s] after the scenario start; every one is after idle_start (moving)
  bool corridor = false;  ///< degenerate along the corridor: velocity and biases are not checked, gravity is
};

void PrintTo(const SimCase& c, std::ostream* os) { *os << c.scenario << " @ " << c.start << " s"; }

std::string case_name(const ::testing::TestParamInfo<SimCase>& param_info) {
  return param_info.param.scenario + "_at_" + std::to_string(static_cast<int>(param_info.param.start));
}

// Tolerances, and why: the accelerometer bias along the horizontal is not separable from tilt
// in 2 s without much rotation, the zero prior keeps it near 0, so |b_a horizontal| / g (0.29 to
// 0.37 deg in these scenarios) goes into the gravity direction; the gyro bias is limited by the
// gyro's angle random walk over 2 s (about 0.0015 rad/s per axis here).
void expect_good(const SimOutcome& o, double max_gravity_deg, bool check_state) {
  EXPECT_GT(o.mean_speed, 0.3) << "the sensor should move during the window";
  EXPECT_LT(o.gravity_error_deg, max_gravity_deg);
  if (!check_state) return;
  EXPECT_LT(o.velocity_error, 0.1);
  EXPECT_LT(o.gyro_bias_error.norm(), 5e-3);
  EXPECT_LT(std::abs(o.acc_bias_error.z()), 0.1);
  EXPECT_LT(o.acc_bias_error.norm(), 0.15);
}

class GravityInitSim : public ::testing::TestWithParam<SimCase> {};

TEST_P(GravityInitSim, GravityWithinHalfADegreeWhileMoving) {
  const SimCase c = GetParam();
  auto outcome = run_sim(c.scenario, c.start);
  ASSERT_TRUE(outcome) << outcome.status().message();
  print(c.scenario + " @" + std::to_string(static_cast<int>(c.start)) + " s", *outcome);
  expect_good(*outcome, 0.5, !c.corridor);
  EXPECT_EQ(outcome->result.acc_scale, 1.0);
}

INSTANTIATE_TEST_SUITE_P(Scenarios, GravityInitSim,
                         ::testing::Values(SimCase{"indoor_easy", 6.0}, SimCase{"indoor_easy", 60.0},
                                           SimCase{"indoor_hard", 45.0, true}, SimCase{"outdoor_01", 8.0},
                                           SimCase{"outdoor_01", 30.0}, SimCase{"outdoor_01", 70.0}, SimCase{"outdoor_01", 100.0},
                                           SimCase{"outdoor_02", 20.0}, SimCase{"outdoor_02", 60.0},
                                           SimCase{"outdoor_02", 110.0}),
                         case_name);

// Windows where the 0.5 deg goal is missed (quick motion in outdoor_02 at 40 s: 0.7 deg; the
// corridor's end at 100 s on indoor_hard's old route, now indoor_blind: 0.51 deg with the old IMU,
// 0.25 deg with the fair one): still well within a degree. (On indoor_hard's new route the
// corridor ends at 96.5 s; windows at 98.5-103 s slide along its axis: |v| 0.58 m/s off.)
class GravityInitSimHard : public ::testing::TestWithParam<SimCase> {};

TEST_P(GravityInitSimHard, GravityWithinADegree) {
  const SimCase c = GetParam();
  auto outcome = run_sim(c.scenario, c.start);
  ASSERT_TRUE(outcome) << outcome.status().message();
  print(c.scenario + " @" + std::to_string(static_cast<int>(c.start)) + " s", *outcome);
  expect_good(*outcome, 1.0, true);
}

INSTANTIATE_TEST_SUITE_P(Scenarios, GravityInitSimHard,
                         ::testing::Values(SimCase{"outdoor_02", 40.0}, SimCase{"indoor_blind", 100.0}), case_name);

// The global start knows the last frame's attitude from the map (registration against a
// gravity-aligned map). Given it, the horizontal accelerometer bias that the window alone leaves
// at its zero prior is resolved: over the moving windows its error falls to less than 60 % of
// what it was (measured: 0.058 -> 0.026 m/s^2; the accelerometer noise over 2 s sets the rest).
TEST(GravityInitSimGiven, TheAttitudeResolvesTheHorizontalAccelerometerBias) {
  double before = 0.0, after = 0.0;
  int windows = 0;
  for (const SimCase& c :
       {SimCase{"indoor_easy", 6.0}, SimCase{"indoor_easy", 60.0}, SimCase{"outdoor_01", 8.0}, SimCase{"outdoor_01", 30.0},
        SimCase{"outdoor_01", 70.0}, SimCase{"outdoor_01", 100.0}, SimCase{"outdoor_02", 20.0}, SimCase{"outdoor_02", 40.0},
        SimCase{"outdoor_02", 60.0}, SimCase{"outdoor_02", 110.0}, SimCase{"indoor_blind", 100.0}}) {
    auto o = run_sim(c.scenario, c.start, {}, {}, 0.002);
    ASSERT_TRUE(o) << c.scenario << " @ " << c.start << ": " << o.status().message();
    std::printf("%-12s @%5.0f s: gravity %.3f -> %.3f deg, horizontal b_a error %.3f -> %.3f m/s^2, vertical %.3f -> %.3f\n",
                c.scenario.c_str(), c.start, o->gravity_error_deg, o->given_gravity_error_deg, o->acc_bias_error.head<2>().norm(),
                o->given_acc_bias_error.head<2>().norm(), std::abs(o->acc_bias_error.z()), std::abs(o->given_acc_bias_error.z()));
    EXPECT_LT(o->given_gravity_error_deg, 0.2) << c.scenario << " @ " << c.start;
    EXPECT_LT(std::abs(o->given_acc_bias_error.z()), 0.1) << c.scenario << " @ " << c.start;
    before += o->acc_bias_error.head<2>().norm();
    after += o->given_acc_bias_error.head<2>().norm();
    ++windows;
  }
  std::printf("mean horizontal accelerometer bias error: %.3f -> %.3f m/s^2 over %d windows\n", before / windows, after / windows,
              windows);
  EXPECT_LT(after, 0.6 * before);
}

// The noise floor behind the two misses above, for the record (slow: run with
// --gtest_also_run_disabled_tests). Eight seeds of three outdoor_02 windows, once without the
// accelerometer bias: what the IMU's and the odometry's noise alone leave (measured: 0.20 deg rms,
// worst 0.45; the accelerometer's 0.02 m/s^2/sqrt(Hz) integrated twice over 2 s allows about
// 0.1 deg per axis); once with it: the horizontal bias's |b| / g (0.34 deg here) on top (0.37 deg
// rms, worst 0.70, 2 of 24 windows over 0.5 deg).
TEST(GravityInitSimNoise, DISABLED_ErrorOverSeeds) {
  for (const bool zero_bias : {true, false}) {
    double sum_sq = 0.0, worst = 0.0;
    int n = 0, over = 0;
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      for (const double start : {20.0, 40.0, 110.0}) {
        ScenarioChange change;
        change.seed = seed;
        change.zero_acc_bias = zero_bias;
        auto o = run_sim("outdoor_02", start, {}, {}, 0.0, change);
        ASSERT_TRUE(o) << o.status().message();
        sum_sq += o->gravity_error_deg * o->gravity_error_deg;
        worst = std::max(worst, o->gravity_error_deg);
        over += o->gravity_error_deg > 0.5 ? 1 : 0;
        ++n;
      }
    }
    std::printf("outdoor_02, %s accelerometer bias, %d windows: gravity error rms %.3f deg, worst %.3f, over 0.5 deg: %d\n",
                zero_bias ? "no" : "the scenario's", n, std::sqrt(sum_sq / n), worst, over);
    if (zero_bias) {
      EXPECT_LT(std::sqrt(sum_sq / n), 0.3);
    }
  }
}

// Windows where the Kinect's narrow view loses the odometry (turning in a room, quick motion):
// the relative-pose residuals give it away, and no state is returned rather than a wrong one.
class GravityInitSimSlipped : public ::testing::TestWithParam<SimCase> {};

TEST_P(GravityInitSimSlipped, RefusesInsteadOfAWrongGravity) {
  const SimCase c = GetParam();
  auto outcome = run_sim(c.scenario, c.start);
  if (outcome) print("NOT REFUSED " + c.scenario, *outcome);
  ASSERT_FALSE(outcome);
  EXPECT_EQ(outcome.status().code(), Status::Code::kDegenerate) << outcome.status().message();
  EXPECT_NE(outcome.status().message().find("disagree"), std::string::npos) << outcome.status().message();
}

INSTANTIATE_TEST_SUITE_P(Scenarios, GravityInitSimSlipped,
                         ::testing::Values(SimCase{"indoor_easy", 25.0}, SimCase{"indoor_easy", 40.0},
                                           SimCase{"indoor_hard", 10.0}, SimCase{"indoor_hard", 35.0}),
                         case_name);

TEST(GravityInitSimMounting, TiltedSensor) {
  Mounting mounting;
  // 25 deg roll and 15 deg pitch of the IMU against the simulated (level) one: about 29 deg.
  mounting.R_imu_tilted =
      (Eigen::AngleAxisd(15.0 * kDeg, Vector3::UnitY()) * Eigen::AngleAxisd(25.0 * kDeg, Vector3::UnitX())).toRotationMatrix();
  for (const SimCase& c : {SimCase{"outdoor_01", 30.0}, SimCase{"indoor_easy", 6.0}}) {
    auto outcome = run_sim(c.scenario, c.start, mounting);
    ASSERT_TRUE(outcome) << outcome.status().message();
    print("tilted " + c.scenario, *outcome);
    EXPECT_GT(outcome->tilt_deg, 25.0);
    expect_good(*outcome, 0.5, true);
  }
}

TEST(GravityInitSimMounting, UpsideDownInG) {
  Mounting mounting;
  mounting.R_imu_tilted = Eigen::AngleAxisd(M_PI, Vector3::UnitX()).toRotationMatrix();
  mounting.acc_unit = kStandardGravity;
  for (const SimCase& c : {SimCase{"outdoor_01", 70.0}, SimCase{"indoor_easy", 6.0}}) {
    auto outcome = run_sim(c.scenario, c.start, mounting);
    ASSERT_TRUE(outcome) << outcome.status().message();
    print("upside down, g: " + c.scenario, *outcome);
    EXPECT_GT(outcome->tilt_deg, 160.0);
    expect_good(*outcome, 0.5, true);
    EXPECT_EQ(outcome->result.acc_scale, kStandardGravity);
    EXPECT_GT(outcome->result.gravity_imu.z(), 0.9) << "gravity points along the IMU's +z when upside down";
  }
}

}  // namespace
}  // namespace tether
