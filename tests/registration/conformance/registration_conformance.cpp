#include "registration_conformance.hpp"

#include "test_scenes.hpp"

#include <tether/engine/host.hpp>
#include <tether/lie.hpp>
#include <tether/params.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

namespace tether::testing {

std::ostream& operator<<(std::ostream& out, const BackendUnderTest& backend) {
  return out << backend.module << " " << backend.params_yaml;
}

std::string backend_test_name(const ::testing::TestParamInfo<BackendUnderTest>& info) {
  std::string name = info.param.label.empty() ? info.param.module : info.param.label;
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return name;
}

std::shared_ptr<RegistrationBackend> make_backend(const BackendUnderTest& backend, int num_threads) {
  static ModuleHost host;
  auto info = host.find(ModuleKind::kRegistration, backend.module);
  EXPECT_TRUE(info.is_ok()) << info.status().to_string();
  if (!info) return nullptr;
  const Config params = Config::parse(backend.params_yaml, "<" + backend.module + " params>");
  std::vector<Diagnostic> problems;
  validate(params, info->params, ValidationOptions{}, problems);
  for (const Diagnostic& problem : problems) ADD_FAILURE() << problem.to_string();
  if (!problems.empty()) return nullptr;
  auto created = host.create<RegistrationBackend>(backend.module);
  EXPECT_TRUE(created.is_ok()) << created.status().to_string();
  if (!created) return nullptr;
  ModuleContext context;
  context.instance_name = "registration";
  context.num_threads = num_threads;
  const Status status = (*created)->configure(with_defaults(params, info->params), context);
  EXPECT_TRUE(status.is_ok()) << status.to_string();
  if (!status) return nullptr;
  return *created;
}

void RegistrationConformance::SetUp() {
  backend_ = make_backend(GetParam());
  ASSERT_NE(backend_, nullptr);
}

namespace {

constexpr double kDeg = M_PI / 180.0;

// Frames 0-5 and the rows of the KITTI pairs, in the shared data folder (not redistributable).
#define KITTI_FRAMES \
  "registration/kitti00/000000.bin", "registration/kitti00/000005.bin", "registration/kitti00/poses_camera0.txt"

// Data is loaded once per process; every backend sees the same downsampled clouds.
const RegistrationPair& pair_named(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, RegistrationPair> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  Result<RegistrationPair> pair = Status::error(Status::Code::kNotFound, "unknown pair " + name);
  if (name == "small_gicp_pair") pair = load_small_gicp_pair(0.25);
  if (name == "kitti00_1_to_0") pair = load_kitti_pair(1, 0, 0.25);
  if (name == "kitti00_5_to_0") pair = load_kitti_pair(5, 0, 0.25);
  if (!pair) {
    ADD_FAILURE() << "cannot load " << name << ": " << pair.status().to_string();
    pair = RegistrationPair{};
  }
  return cache.emplace(name, std::move(pair.value())).first->second;
}

struct Models {
  std::shared_ptr<const SourceModel> source;
  std::shared_ptr<const TargetModel> target;
};

// Scan-to-map style for the small pair (target from a cloud), scan-to-scan style for KITTI
// (target from the frame's source model), so that both build_target overloads are exercised.
Models build_models(const RegistrationBackend& backend, const RegistrationPair& pair) {
  Models models;
  auto source = backend.build_source(pair.source);
  EXPECT_TRUE(source.is_ok()) << pair.name << ": " << source.status().to_string();
  if (!source) return models;
  models.source = *source;
  if (pair.name == "small_gicp_pair") {
    auto target = backend.build_target(pair.target);
    EXPECT_TRUE(target.is_ok()) << pair.name << ": " << target.status().to_string();
    if (target) models.target = *target;
  } else {
    auto target_frame = backend.build_source(pair.target);
    EXPECT_TRUE(target_frame.is_ok()) << pair.name << ": " << target_frame.status().to_string();
    if (!target_frame) return models;
    auto target = backend.build_target(**target_frame);
    EXPECT_TRUE(target.is_ok()) << pair.name << ": " << target.status().to_string();
    if (target) models.target = *target;
  }
  return models;
}

bool terms_finite(const RegistrationTerms& terms) {
  return std::isfinite(terms.cost) && terms.gradient.allFinite() && terms.hessian.allFinite();
}

// Aligns `pair` from `T_init` and reports the errors against the reference.
struct AlignOutcome {
  bool ok = false;
  double rotation_error = std::numeric_limits<double>::infinity();
  double translation_error = std::numeric_limits<double>::infinity();
  int iterations = 0;
  Vector3 translation_residual = Vector3::Zero();  ///< of T_reference^-1 * T_estimate [m]
};

AlignOutcome align_pair(const RegistrationBackend& backend, const Models& models, const RegistrationPair& pair,
                        const Isometry3& T_init) {
  AlignOutcome outcome;
  AlignSettings settings;
  settings.max_iterations = 50;
  auto result = backend.align(*models.target, *models.source, T_init, settings);
  if (!result) return outcome;
  outcome.ok = true;
  outcome.rotation_error = rotation_error(pair.T_target_source, result->T_target_source);
  outcome.translation_error = translation_error(pair.T_target_source, result->T_target_source);
  outcome.iterations = result->iterations;
  outcome.translation_residual = (pair.T_target_source.inverse() * result->T_target_source).translation();
  return outcome;
}

void check_pair_from(const RegistrationBackend& backend, const std::string& name, const Isometry3* T_init) {
  const RegistrationPair& pair = pair_named(name);
  ASSERT_FALSE(pair.source.empty());
  const Models models = build_models(backend, pair);
  ASSERT_TRUE(models.source && models.target);
  const Isometry3 init = T_init != nullptr ? *T_init : Isometry3::Identity();
  const AlignOutcome outcome = align_pair(backend, models, pair, init);
  ASSERT_TRUE(outcome.ok);
  std::printf(
      "[ result   ] %s from %s: %.1f mm / %.3f deg in %d iterations (%zu source, %zu target points; "
      "residual %.3f %.3f %.3f m)\n",
      name.c_str(), T_init ? "the given guess" : "identity", outcome.translation_error * 1e3, outcome.rotation_error / kDeg,
      outcome.iterations, pair.source.size(), pair.target.size(), outcome.translation_residual.x(),
      outcome.translation_residual.y(), outcome.translation_residual.z());
  ::testing::Test::RecordProperty(name + "_error_mm", std::to_string(outcome.translation_error * 1e3));
  ::testing::Test::RecordProperty(name + "_error_deg", std::to_string(outcome.rotation_error / kDeg));
  EXPECT_LT(outcome.rotation_error, pair.max_rotation_error);
  EXPECT_LT(outcome.translation_error, pair.max_translation_error);
}

}  // namespace

// --- real data --------------------------------------------------------------------------------

TEST_P(RegistrationConformance, SmallGicpPairFromIdentity) { check_pair_from(*backend_, "small_gicp_pair", nullptr); }

TEST_P(RegistrationConformance, Kitti1To0FromIdentity) {
  TETHER_SKIP_WITHOUT_SHARED_DATA(KITTI_FRAMES);
  check_pair_from(*backend_, "kitti00_1_to_0", nullptr);
}

TEST_P(RegistrationConformance, Kitti5To0FromConstantVelocityGuess) {
  TETHER_SKIP_WITHOUT_SHARED_DATA(KITTI_FRAMES);
  // Frame 5 is 4.3 m ahead: start from the motion of frame 1 extrapolated (what odometry
  // would predict), which is still ~0.1 m and ~0.1 deg off per frame.
  auto T_0_1 = kitti_T_velo0_velo(1);
  ASSERT_TRUE(T_0_1.is_ok()) << T_0_1.status().to_string();
  const Vector6 xi = se3_log(*T_0_1);
  const Isometry3 guess = se3_exp(5.0 * xi);
  check_pair_from(*backend_, "kitti00_5_to_0", &guess);
}

TEST_P(RegistrationConformance, Kitti5To0AgreesWithChainedPairs) {
  TETHER_SKIP_WITHOUT_SHARED_DATA(KITTI_FRAMES);
  // The reference rows do not describe these scans to better than ~0.17 m per frame (see
  // load_kitti_pair), so the accuracy that the data can show is checked against the scans
  // themselves: the direct 5 -> 0 registration and the chain of the five consecutive ones
  // (independent pairs) must agree. No ground truth is used, not even for the guesses.
  std::vector<std::shared_ptr<const SourceModel>> frames;
  std::vector<std::shared_ptr<const TargetModel>> targets;
  for (int k = 0; k <= 5; ++k) {
    auto cloud = load_kitti_frame(k, 0.25);
    ASSERT_TRUE(cloud.is_ok()) << cloud.status().to_string();
    auto frame = backend_->build_source(*cloud);
    ASSERT_TRUE(frame.is_ok()) << frame.status().to_string();
    auto target = backend_->build_target(**frame);
    ASSERT_TRUE(target.is_ok()) << target.status().to_string();
    frames.push_back(*frame);
    targets.push_back(*target);
  }
  AlignSettings settings;
  settings.max_iterations = 50;
  Isometry3 chained = Isometry3::Identity();
  Isometry3 increment = Isometry3::Identity();
  Isometry3 first_increment = Isometry3::Identity();
  for (int k = 1; k <= 5; ++k) {
    auto aligned = backend_->align(*targets[k - 1], *frames[k], increment, settings);
    ASSERT_TRUE(aligned.is_ok()) << k << " -> " << k - 1 << ": " << aligned.status().to_string();
    increment = aligned->T_target_source;
    if (k == 1) first_increment = increment;
    chained = chained * increment;
  }
  // Constant velocity from the registration's own 1 -> 0.
  auto direct = backend_->align(*targets[0], *frames[5], se3_exp(5.0 * se3_log(first_increment)), settings);
  ASSERT_TRUE(direct.is_ok()) << direct.status().to_string();
  const double rot = rotation_error(chained, direct->T_target_source);
  const double trans = translation_error(chained, direct->T_target_source);
  std::printf("[ result   ] KITTI 00 5 -> 0 direct vs chained 1 -> 0 ... 5 -> 4: %.1f mm / %.3f deg (%.3f m travelled)\n",
              trans * 1e3, rot / kDeg, chained.translation().norm());
  RecordProperty("kitti00_5_to_0_vs_chain_mm", std::to_string(trans * 1e3));
  RecordProperty("kitti00_5_to_0_vs_chain_deg", std::to_string(rot / kDeg));
  // Measured: 7-12 mm and 0.03-0.14 deg for the in-tree backends (0.25 m inputs).
  EXPECT_LT(rot, 0.3 * kDeg);
  EXPECT_LT(trans, 0.05);
}

TEST_P(RegistrationConformance, ConvergesFromRandomInitialErrors) {
  // Odometry without an IMU, the refinement of a global hypothesis and re-localization start
  // registration without a prediction: from up to 1 m and 5 deg off, every run on every real
  // pair must land where the backend lands from the reference itself.
  std::mt19937 rng(20240601);
#ifdef TETHER_REGISTRATION_QUICK
  const int trials_per_pair = 2;  // sanitizer builds: the same code paths, fewer repetitions
#else
  const int trials_per_pair = 20;
#endif
  const bool kitti = testing::missing_shared_data({KITTI_FRAMES}).empty();
  for (const std::string name : {"small_gicp_pair", "kitti00_1_to_0", "kitti00_5_to_0"}) {
    if (!kitti && name != "small_gicp_pair") continue;
    const RegistrationPair& pair = pair_named(name);
    ASSERT_FALSE(pair.source.empty());
    const Models models = build_models(*backend_, pair);
    ASSERT_TRUE(models.source && models.target);
    // The basin is measured around the pose the backend reaches from the reference itself
    // (the absolute accuracy is the business of the tests above), with the tolerances of the
    // small pair (0.5 deg / 0.1 m).
    auto converged = backend_->align(*models.target, *models.source, pair.T_target_source, AlignSettings{});
    ASSERT_TRUE(converged.is_ok()) << converged.status().to_string();
    RegistrationPair basin = pair;
    basin.T_target_source = converged->T_target_source;
    int pair_successes = 0;
    std::vector<double> times_ms;
    for (int trial = 0; trial < trials_per_pair; ++trial) {
      const Isometry3 T_init = pair.T_target_source * random_perturbation(rng, 5.0 * kDeg, 1.0);
      const auto start = std::chrono::steady_clock::now();
      const AlignOutcome outcome = align_pair(*backend_, models, basin, T_init);
      times_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
      const bool success = outcome.ok && outcome.rotation_error < 0.5 * kDeg && outcome.translation_error < 0.1;
      pair_successes += success ? 1 : 0;
      if (!success) {
        std::printf("[ miss     ] %s from %.1f deg / %.2f m: %.1f mm / %.3f deg\n", name.c_str(),
                    rotation_angle(T_init.inverse() * pair.T_target_source) / kDeg,
                    (T_init.inverse() * pair.T_target_source).translation().norm(), outcome.translation_error * 1e3,
                    outcome.rotation_error / kDeg);
      }
    }
    const double rate = static_cast<double>(pair_successes) / trials_per_pair;
    std::nth_element(times_ms.begin(), times_ms.begin() + times_ms.size() / 2, times_ms.end());
    std::printf("[ result   ] %s: %d / %d random initial errors (<= 5 deg, <= 1 m) converged (median %.1f ms an alignment)\n",
                name.c_str(), pair_successes, trials_per_pair, times_ms[times_ms.size() / 2]);
    RecordProperty(name + "_success_rate", std::to_string(rate));
#ifndef TETHER_REGISTRATION_QUICK
    EXPECT_GE(rate, GetParam().min_success_rate) << name;
#endif
  }
  if (!kitti) GTEST_SKIP() << "small_gicp_pair passed; the KITTI pairs " << testing::missing_shared_data({KITTI_FRAMES});
}

// --- derivatives ------------------------------------------------------------------------------

TEST_P(RegistrationConformance, GradientMatchesNumericalGradient) {
  // A sparse subset keeps the chance that a central difference straddles a voxel boundary
  // (where a piecewise error jumps) low; each axis also tries three step sizes.
  const RegistrationPair& pair = pair_named("small_gicp_pair");
  ASSERT_FALSE(pair.source.empty());
  auto target = backend_->build_target(pair.target);
  ASSERT_TRUE(target.is_ok()) << target.status().to_string();
  auto full_source = backend_->build_source(pair.source);
  ASSERT_TRUE(full_source.is_ok());
  PointCloud subset;
  for (std::size_t i = 0; i < pair.source.size(); i += 23) subset.points.push_back(pair.source.points[i]);
  auto source = backend_->build_source(subset);
  ASSERT_TRUE(source.is_ok()) << source.status().to_string();

  std::mt19937 rng(7);
  for (int pose = 0; pose < 3; ++pose) {
    const Isometry3 T = pair.T_target_source * random_perturbation(rng, 2.0 * kDeg, 0.1);
    RegistrationTerms terms;
    ASSERT_TRUE(backend_->evaluate(**target, **source, T, terms).is_ok());
    ASSERT_GT(terms.inliers, 0u);
    const double scale = terms.gradient.cwiseAbs().maxCoeff();
    for (int axis = 0; axis < 6; ++axis) {
      double best = std::numeric_limits<double>::infinity();
      double best_numeric = 0.0;
      for (const double h : {1e-4, 1e-5, 1e-6}) {
        Vector6 step = Vector6::Zero();
        step[axis] = h;
        RegistrationTerms plus, minus;
        ASSERT_TRUE(backend_->evaluate(**target, **source, T * se3_exp(step), plus).is_ok());
        ASSERT_TRUE(backend_->evaluate(**target, **source, T * se3_exp(-step), minus).is_ok());
        const double numeric = (plus.cost - minus.cost) / (2.0 * h);
        if (std::abs(numeric - terms.gradient[axis]) < best) {
          best = std::abs(numeric - terms.gradient[axis]);
          best_numeric = numeric;
        }
      }
      EXPECT_LE(best, 1e-3 * scale + 1e-6) << "axis " << axis << ": analytic " << terms.gradient[axis] << ", numeric "
                                           << best_numeric << " (pose " << pose << ")";
    }
  }
}

TEST_P(RegistrationConformance, HessianIsSymmetricPositiveSemiDefinite) {
  const RegistrationPair& pair = pair_named("small_gicp_pair");
  ASSERT_FALSE(pair.source.empty());
  const Models models = build_models(*backend_, pair);
  ASSERT_TRUE(models.source && models.target);
  std::mt19937 rng(11);
  for (int pose = 0; pose < 5; ++pose) {
    const Isometry3 T = pair.T_target_source * random_perturbation(rng, 5.0 * kDeg, 0.3);
    RegistrationTerms terms;
    ASSERT_TRUE(backend_->evaluate(*models.target, *models.source, T, terms).is_ok());
    ASSERT_TRUE(terms_finite(terms));
    EXPECT_GT(terms.inliers, terms.num_points / 4);
    EXPECT_EQ(terms.num_points, models.source->size());
    const double norm = terms.hessian.cwiseAbs().maxCoeff();
    ASSERT_GT(norm, 0.0);
    EXPECT_LE((terms.hessian - terms.hessian.transpose()).cwiseAbs().maxCoeff(), 1e-12 * norm);
    Eigen::SelfAdjointEigenSolver<Matrix6> solver(terms.hessian);
    EXPECT_GE(solver.eigenvalues().minCoeff(), -1e-9 * norm) << solver.eigenvalues().transpose();
    // The Gauss-Newton step is a descent direction of the cost.
    const Vector6 step = terms.hessian.ldlt().solve(-terms.gradient);
    EXPECT_LT(terms.gradient.dot(step), 0.0);
  }
}

TEST_P(RegistrationConformance, CorridorHessianIsDegenerateAlongTheAxis) {
  // 5 m x 3 m, placed so that walls, floor and ceiling run through the middle of voxels of
  // 1 m (a narrower tube would make every voxel a corner of two surfaces).
  PointCloud target_cloud = make_corridor(40.0, 5.0, 3.0, 0.1, 0.002, 1);
  PointCloud source_cloud = make_corridor(40.0, 5.0, 3.0, 0.1, 0.002, 2);
  for (PointCloud* cloud : {&target_cloud, &source_cloud}) {
    for (Eigen::Vector3f& p : cloud->points) p.z() -= 1.5f;
  }
  auto target = backend_->build_target(target_cloud);
  ASSERT_TRUE(target.is_ok()) << target.status().to_string();
  auto source = backend_->build_source(source_cloud);
  ASSERT_TRUE(source.is_ok()) << source.status().to_string();
  RegistrationTerms terms;
  ASSERT_TRUE(backend_->evaluate(**target, **source, Isometry3::Identity(), terms).is_ok());
  ASSERT_TRUE(terms_finite(terms));
  Eigen::SelfAdjointEigenSolver<Matrix6> solver(terms.hessian);
  const Eigen::Matrix<double, 6, 1> values = solver.eigenvalues();
  const Vector6 weakest = solver.eigenvectors().col(0);
  std::printf(
      "[ result   ] corridor Hessian eigenvalues: %s; weakest direction %s\n",
      [&] {
        std::ostringstream s;
        s << values.transpose();
        return s.str();
      }()
          .c_str(),
      [&] {
        std::ostringstream s;
        s << weakest.transpose();
        return s.str();
      }()
          .c_str());
  // The weakest direction is translation along the corridor (x) ...
  EXPECT_GT(std::abs(weakest[3]), 0.95);
  // ... and it is far weaker than translation across the corridor or vertically.
  EXPECT_LT(values[0], 0.05 * std::min(terms.hessian(4, 4), terms.hessian(5, 5)))
      << "diagonal " << terms.hessian.diagonal().transpose();
  EXPECT_LT(values[0], 1e-3 * values[5]);
}

TEST_P(RegistrationConformance, ThinWallsKeepTheirFaces) {
  // A building map holds both faces of every wall, and one voxel of 1 m can hold both faces of
  // a 0.1-0.3 m wall (the partition here and the outer walls). A scan sees one face only; from
  // the true pose it must stay there, not be drawn toward the middle of the wall.
  // The floor on a voxel boundary and inside a voxel with the slab's underside.
  for (const auto& [thickness, floor_z] :
       {std::pair{0.1, 0.0}, std::pair{0.2, 0.0}, std::pair{0.1, 0.37}, std::pair{0.2, 0.37}}) {
    const double x0 = 0.43;  // the partition's first face, inside the voxel [0, 1) of a 1 m grid
    const std::vector<Box> rooms = make_partitioned_rooms(thickness, x0, floor_z);
    const PointCloud map = sample_box_surfaces(rooms, 0.07, 0.004, 7);
    auto target = backend_->build_target(map);
    ASSERT_TRUE(target.is_ok()) << target.status().to_string();
    struct View {
      const char* side;
      Eigen::Vector3d position;
      double yaw;
    };
    for (const View& view : {View{"west", {x0 - 2.4, 0.9, floor_z + 1.4}, 25.0},
                             View{"east", {x0 + thickness + 2.6, -0.7, floor_z + 1.1}, -140.0}}) {
      Isometry3 T_map_sensor = Isometry3::Identity();
      T_map_sensor.linear() =
          (Eigen::AngleAxisd(view.yaw * kDeg, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(2.0 * kDeg, Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
      T_map_sensor.translation() = view.position;
      const PointCloud scan = downsample(ray_cast(rooms, T_map_sensor, 32, 900, 0.01, 11), 0.1);
      auto source = backend_->build_source(scan);
      ASSERT_TRUE(source.is_ok()) << source.status().to_string();
      AlignSettings settings;
      settings.max_iterations = 50;
      auto aligned = backend_->align(**target, **source, T_map_sensor, settings);
      ASSERT_TRUE(aligned.is_ok()) << aligned.status().to_string();
      const Isometry3 error = T_map_sensor.inverse() * aligned->T_target_source;
      const Vector3 residual = T_map_sensor.linear() * error.translation();  // map frame
      std::printf(
          "[ result   ] %.1f m wall, floor at %.2f m, %s side: %.1f mm (x %.1f y %.1f z %.1f) / %.3f deg (%zu scan, %zu map "
          "points)\n",
          thickness, floor_z, view.side, error.translation().norm() * 1e3, residual.x() * 1e3, residual.y() * 1e3,
          residual.z() * 1e3, rotation_angle(error) / kDeg, scan.size(), map.size());
      EXPECT_LT(error.translation().norm(), 0.01) << thickness << " m wall, " << view.side << " side";
      EXPECT_LT(rotation_angle(error), 0.1 * kDeg) << thickness << " m wall, " << view.side << " side";
    }
  }
}

// --- bad input ---------------------------------------------------------------------------------

namespace {

void expect_clear_failure(const Status& status, const std::string& what) {
  EXPECT_FALSE(status.is_ok()) << what << " was accepted";
  EXPECT_FALSE(status.message().empty()) << what << ": the status has no message";
}

template <typename T>
void expect_clear_failure(const Result<T>& result, const std::string& what) {
  expect_clear_failure(result.status(), what);
}

PointCloud cloud_of(std::vector<Eigen::Vector3f> points) {
  PointCloud cloud;
  cloud.points = std::move(points);
  return cloud;
}

class ForeignSource final : public SourceModel {
 public:
  std::size_t size() const override { return 1; }
};
class ForeignTarget final : public TargetModel {
 public:
  std::size_t size() const override { return 1; }
};

// Clouds that a backend either rejects with a status or handles with finite results.
void expect_handled(const RegistrationBackend& backend, const PointCloud& cloud, const std::string& what) {
  auto source = backend.build_source(cloud);
  auto target = backend.build_target(cloud);
  if (!source) {
    EXPECT_FALSE(source.status().message().empty()) << what;
  }
  if (!target) {
    EXPECT_FALSE(target.status().message().empty()) << what;
  }
  if (!source || !target) return;
  RegistrationTerms terms;
  const Status status = backend.evaluate(**target, **source, Isometry3::Identity(), terms);
  if (!status) {
    EXPECT_FALSE(status.message().empty()) << what;
    return;
  }
  EXPECT_TRUE(terms_finite(terms)) << what;
  auto aligned = backend.align(**target, **source, Isometry3::Identity(), AlignSettings{});
  if (aligned) {
    EXPECT_TRUE(aligned->T_target_source.matrix().allFinite()) << what;
  } else {
    EXPECT_FALSE(aligned.status().message().empty()) << what;
  }
}

}  // namespace

TEST_P(RegistrationConformance, RejectsEmptyClouds) {
  const PointCloud empty;
  expect_clear_failure(backend_->build_source(empty), "an empty source");
  expect_clear_failure(backend_->build_target(empty), "an empty target");
}

TEST_P(RegistrationConformance, RejectsNonFinitePoints) {
  PointCloud cloud = make_corridor(10.0, 2.0, 2.5, 0.1, 0.005, 3);
  PointCloud with_nan = cloud;
  with_nan.points[17].y() = std::numeric_limits<float>::quiet_NaN();
  expect_clear_failure(backend_->build_source(with_nan), "a source with NaN");
  expect_clear_failure(backend_->build_target(with_nan), "a target with NaN");
  PointCloud with_inf = cloud;
  with_inf.points[5].z() = std::numeric_limits<float>::infinity();
  expect_clear_failure(backend_->build_source(with_inf), "a source with Inf");
  expect_clear_failure(backend_->build_target(with_inf), "a target with Inf");
}

TEST_P(RegistrationConformance, HandlesTooFewPoints) {
  const PointCloud few = cloud_of({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}});
  // Five points make no target model worth the name.
  expect_clear_failure(backend_->build_target(few), "a five-point target");
  expect_handled(*backend_, few, "five points");
}

TEST_P(RegistrationConformance, RejectsIdenticalAndCollinearPoints) {
  const PointCloud identical = cloud_of(std::vector<Eigen::Vector3f>(500, Eigen::Vector3f(1.0f, 2.0f, 3.0f)));
  expect_clear_failure(backend_->build_source(identical), "identical source points");
  expect_clear_failure(backend_->build_target(identical), "identical target points");
  std::vector<Eigen::Vector3f> line;
  for (int i = 0; i < 500; ++i) line.emplace_back(0.02f * i, 1.0f + 0.01f * i, -0.5f);
  expect_clear_failure(backend_->build_source(cloud_of(line)), "collinear source points");
  expect_clear_failure(backend_->build_target(cloud_of(line)), "collinear target points");
}

TEST_P(RegistrationConformance, CoplanarPointsGiveARankDeficientHessian) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(-5.0f, 5.0f);
  std::vector<Eigen::Vector3f> plane;
  for (int i = 0; i < 4000; ++i) plane.emplace_back(unit(rng), unit(rng), 0.0f);
  const PointCloud cloud = cloud_of(plane);
  expect_handled(*backend_, cloud, "coplanar points");
  auto source = backend_->build_source(cloud);
  auto target = backend_->build_target(cloud);
  if (!source || !target) return;  // rejecting a plane with a status is allowed
  RegistrationTerms terms;
  ASSERT_TRUE(backend_->evaluate(**target, **source, Isometry3::Identity(), terms).is_ok());
  Eigen::SelfAdjointEigenSolver<Matrix6> solver(terms.hessian);
  const Vector6 values = solver.eigenvalues();
  // x, y and yaw are unobservable on a plane: three eigenvalues far below the largest.
  EXPECT_LT(values[2], 0.05 * values[5]) << values.transpose();
}

TEST_P(RegistrationConformance, RejectsForeignModelsAndNonFinitePoses) {
  const PointCloud cloud = make_corridor(10.0, 2.0, 2.5, 0.1, 0.005, 4);
  auto source = backend_->build_source(cloud);
  ASSERT_TRUE(source.is_ok()) << source.status().to_string();
  auto target = backend_->build_target(cloud);
  ASSERT_TRUE(target.is_ok()) << target.status().to_string();
  const ForeignSource foreign_source;
  const ForeignTarget foreign_target;
  RegistrationTerms terms;
  expect_clear_failure(backend_->evaluate(foreign_target, **source, Isometry3::Identity(), terms), "a foreign target");
  expect_clear_failure(backend_->evaluate(**target, foreign_source, Isometry3::Identity(), terms), "a foreign source");
  expect_clear_failure(backend_->build_target(foreign_source), "a target from a foreign source");
  expect_clear_failure(backend_->align(foreign_target, **source, Isometry3::Identity(), AlignSettings{}),
                       "aligning to a foreign target");
  Isometry3 bad = Isometry3::Identity();
  bad.translation().x() = std::numeric_limits<double>::quiet_NaN();
  expect_clear_failure(backend_->evaluate(**target, **source, bad, terms), "a NaN pose");
  auto incremental = backend_->create_incremental_target();
  ASSERT_TRUE(incremental.is_ok());
  expect_clear_failure((*incremental)->insert(foreign_source, Isometry3::Identity()), "inserting a foreign source");
}

TEST_P(RegistrationConformance, NoOverlapIsOkWithZeroTerms) {
  const RegistrationPair& pair = pair_named("small_gicp_pair");
  ASSERT_FALSE(pair.source.empty());
  const Models models = build_models(*backend_, pair);
  ASSERT_TRUE(models.source && models.target);
  Isometry3 far = Isometry3::Identity();
  far.translation() = Vector3(5000.0, -3000.0, 200.0);
  RegistrationTerms terms;
  terms.cost = 42.0;
  ASSERT_TRUE(backend_->evaluate(*models.target, *models.source, far, terms).is_ok());
  EXPECT_EQ(terms.inliers, 0u);
  EXPECT_EQ(terms.num_points, models.source->size());
  EXPECT_EQ(terms.cost, 0.0);
  EXPECT_TRUE(terms.gradient.isZero());
  EXPECT_TRUE(terms.hessian.isZero());
  auto aligned = backend_->align(*models.target, *models.source, far, AlignSettings{});
  expect_clear_failure(aligned, "aligning without overlap");
}

// --- incremental targets, serialization, threads ------------------------------------------------

TEST_P(RegistrationConformance, IncrementalOdometryOnKitti) {
  TETHER_SKIP_WITHOUT_SHARED_DATA(KITTI_FRAMES);
  // Frame-to-local-map odometry over KITTI 00 frames 0-5 against the ground truth.
  auto map = backend_->create_incremental_target();
  ASSERT_TRUE(map.is_ok()) << map.status().to_string();
  EXPECT_EQ((*map)->size(), 0u);
  Isometry3 T_0_prev = Isometry3::Identity();
  Isometry3 velocity = Isometry3::Identity();
  for (int k = 0; k <= 5; ++k) {
    auto cloud = load_kitti_frame(k, 0.5);
    ASSERT_TRUE(cloud.is_ok()) << cloud.status().to_string();
    auto frame = backend_->build_source(*cloud);
    ASSERT_TRUE(frame.is_ok()) << frame.status().to_string();
    Isometry3 T_0_k = Isometry3::Identity();
    if (k > 0) {
      auto aligned = backend_->align(**map, **frame, T_0_prev * velocity, AlignSettings{});
      ASSERT_TRUE(aligned.is_ok()) << "frame " << k << ": " << aligned.status().to_string();
      T_0_k = aligned->T_target_source;
      velocity = T_0_prev.inverse() * T_0_k;
    }
    const std::size_t before = (*map)->size();
    ASSERT_TRUE((*map)->insert(**frame, T_0_k).is_ok());
    EXPECT_GT((*map)->size(), before == 0 ? 0u : before / 2);
    (*map)->evict_older_than(3);
    T_0_prev = T_0_k;
  }
  auto truth = kitti_T_velo0_velo(5);
  ASSERT_TRUE(truth.is_ok());
  const double rot = rotation_error(*truth, T_0_prev);
  const double trans = translation_error(*truth, T_0_prev);
  std::printf("[ result   ] KITTI 00 odometry 0->5 (local map): %.1f mm / %.3f deg\n", trans * 1e3, rot / kDeg);
  // Held to the tolerance of the direct 5 -> 0 pair (see load_kitti_pair).
  const RegistrationPair& direct = pair_named("kitti00_5_to_0");
  EXPECT_LT(rot, direct.max_rotation_error);
  EXPECT_LT(trans, direct.max_translation_error);
  // Eviction forgets: keeping only the last insertion leaves at most the voxels it touched.
  const std::size_t full = (*map)->size();
  (*map)->evict_older_than(0);
  EXPECT_LT((*map)->size(), full);
  EXPECT_GT((*map)->size(), 0u);
}

TEST_P(RegistrationConformance, SavedTargetsLoadIdentically) {
  const PointCloud cloud = make_corridor(20.0, 2.0, 2.5, 0.1, 0.005, 6);
  auto target = backend_->build_target(cloud);
  ASSERT_TRUE(target.is_ok()) << target.status().to_string();
  std::stringstream stream;
  const Status saved = backend_->save_target(**target, stream);
  if (saved.code() == Status::Code::kUnsupported) GTEST_SKIP() << "the backend does not serialize targets";
  ASSERT_TRUE(saved.is_ok()) << saved.to_string();
  auto loaded = backend_->load_target(stream);
  ASSERT_TRUE(loaded.is_ok()) << loaded.status().to_string();
  EXPECT_EQ((*loaded)->size(), (*target)->size());
  auto source = backend_->build_source(make_corridor(20.0, 2.0, 2.5, 0.1, 0.005, 7));
  ASSERT_TRUE(source.is_ok());
  Isometry3 T = Isometry3::Identity();
  T.translation() = Vector3(0.1, 0.05, -0.02);
  RegistrationTerms a, b;
  ASSERT_TRUE(backend_->evaluate(**target, **source, T, a).is_ok());
  ASSERT_TRUE(backend_->evaluate(**loaded, **source, T, b).is_ok());
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_NEAR(a.cost, b.cost, 1e-9 * std::abs(a.cost));
  // Garbage is a parse error, not a crash.
  std::stringstream garbage("this is not a target");
  expect_clear_failure(backend_->load_target(garbage), "loading garbage");
  std::string truncated = stream.str();
  std::stringstream again;
  ASSERT_TRUE(backend_->save_target(**target, again).is_ok());
  truncated = again.str().substr(0, again.str().size() / 2);
  std::stringstream half(truncated);
  expect_clear_failure(backend_->load_target(half), "loading a truncated target");
}

TEST_P(RegistrationConformance, FingerprintIsStableForEqualParameters) {
  auto other = make_backend(GetParam(), 1);
  ASSERT_NE(other, nullptr);
  EXPECT_FALSE(backend_->target_fingerprint().empty());
  EXPECT_EQ(backend_->target_fingerprint(), other->target_fingerprint());
}

TEST_P(RegistrationConformance, ThreadCountDoesNotChangeTheResult) {
  auto single = make_backend(GetParam(), 1);
  ASSERT_NE(single, nullptr);
  const RegistrationPair& pair = pair_named("small_gicp_pair");
  ASSERT_FALSE(pair.source.empty());
  auto source_1 = single->build_source(pair.source);
  auto target_1 = single->build_target(pair.target);
  auto source_2 = backend_->build_source(pair.source);
  auto target_2 = backend_->build_target(pair.target);
  ASSERT_TRUE(source_1 && target_1 && source_2 && target_2);
  RegistrationTerms a, b;
  ASSERT_TRUE(single->evaluate(**target_1, **source_1, pair.T_target_source, a).is_ok());
  ASSERT_TRUE(backend_->evaluate(**target_2, **source_2, pair.T_target_source, b).is_ok());
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_NEAR(a.cost, b.cost, 1e-9 * a.cost);
  EXPECT_LE((a.hessian - b.hessian).cwiseAbs().maxCoeff(), 1e-9 * a.hessian.cwiseAbs().maxCoeff());
  // Concurrent const calls on shared models agree as well.
  RegistrationTerms c, d;
  std::thread worker([&] { ASSERT_TRUE(backend_->evaluate(**target_2, **source_2, pair.T_target_source, c).is_ok()); });
  ASSERT_TRUE(backend_->evaluate(**target_2, **source_2, pair.T_target_source, d).is_ok());
  worker.join();
  EXPECT_EQ(c.cost, d.cost);
}

}  // namespace tether::testing
