// Unit tests of the evaluation: association, Umeyama, statistics, APE/RPE pairs, corruptions,
// and the failures a user meets (empty, malformed, no overlap).
#include <tether/engine/eval.hpp>
#include <tether/io.hpp>
#include <tether/lie.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

namespace tether {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  fs::path dir = fs::temp_directory_path() /
                 ("tether_eval_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

std::string write_file(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

Isometry3 pose(double x, double y, double z, double yaw = 0.0) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Vector3::UnitZ()).toRotationMatrix();
  T.translation() = Vector3(x, y, z);
  return T;
}

// A 1 m/s walk along a gentle curve, 10 Hz, `seconds` long.
std::vector<ReferencePose> curve(double seconds, double start = 0.0) {
  std::vector<ReferencePose> poses;
  for (int i = 0; i * 0.1 <= seconds + 1e-9; ++i) {
    const double t = start + i * 0.1;
    ReferencePose p;
    p.stamp = t;
    p.T_world_imu = pose(10.0 * std::sin(0.05 * t), 10.0 * (1.0 - std::cos(0.05 * t)), 0.1 * std::sin(t), 0.05 * t);
    poses.push_back(p);
  }
  return poses;
}

// ---------------------------------------------------------------------------------------------
// Association

TEST(Associate, NearestWithinMaxDiff) {
  const std::vector<double> ref = {0.0, 1.0, 2.0, 3.0, 4.0};
  const std::vector<double> est = {0.004, 1.02, 2.009, 3.0};
  auto a = associate(ref, est, {0.01, 0.0});
  ASSERT_TRUE(a.is_ok()) << a.status().to_string();
  // 1.02 is 0.02 s away: dropped.
  EXPECT_EQ(a->ref_indices, (std::vector<std::size_t>{0, 2, 3}));
  EXPECT_EQ(a->est_indices, (std::vector<std::size_t>{0, 2, 3}));
}

TEST(Associate, WalksTheShorterAndMayReuseAStamp) {
  // The reference is shorter: each reference stamp takes its nearest estimate, twice the same one here.
  const std::vector<double> ref = {1.0, 1.004};
  const std::vector<double> est = {0.0, 0.5, 1.002, 2.0};
  auto a = associate(ref, est, {0.01, 0.0});
  ASSERT_TRUE(a.is_ok());
  EXPECT_EQ(a->ref_indices, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(a->est_indices, (std::vector<std::size_t>{2, 2}));
}

TEST(Associate, TieTakesTheFirst) {
  const std::vector<double> ref = {0.0, 0.5, 1.0, 1.5};
  const std::vector<double> est = {0.75};  // 0.25 from both 0.5 and 1.0
  auto a = associate(ref, est, {0.3, 0.0});
  ASSERT_TRUE(a.is_ok());
  EXPECT_EQ(a->ref_indices, (std::vector<std::size_t>{1}));
}

TEST(Associate, OffsetShiftsTheEstimate) {
  const std::vector<double> ref = {10.0, 11.0, 12.0};
  const std::vector<double> est = {0.0, 1.0, 2.0};
  EXPECT_FALSE(associate(ref, est, {0.01, 0.0}).is_ok());
  auto a = associate(ref, est, {0.01, 10.0});
  ASSERT_TRUE(a.is_ok());
  EXPECT_EQ(a->size(), 3u);
}

TEST(Associate, SortedSearchAgreesWithBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 100.0);
  std::vector<double> ref(500), est(300);
  for (double& t : ref) t = std::round(u(rng) * 100.0) / 100.0;  // duplicates on purpose
  for (double& t : est) t = u(rng);
  std::vector<double> sorted_ref = ref;
  std::sort(sorted_ref.begin(), sorted_ref.end());
  // The unsorted list takes the linear path, the sorted one the binary search.
  auto a = associate(sorted_ref, est, {0.02, 0.0});
  ASSERT_TRUE(a.is_ok());
  for (std::size_t k = 0; k < a->size(); ++k) {
    const double q = est[a->est_indices[k]];
    std::size_t best = 0;
    for (std::size_t i = 1; i < sorted_ref.size(); ++i) {
      if (std::abs(sorted_ref[i] - q) < std::abs(sorted_ref[best] - q)) best = i;
    }
    EXPECT_EQ(a->ref_indices[k], best);
  }
  auto b = associate(ref, est, {0.02, 0.0});
  ASSERT_TRUE(b.is_ok());
  EXPECT_EQ(b->size(), a->size());
}

TEST(Associate, NoOverlapIsAClearError) {
  auto a = associate({0.0, 1.0, 2.0}, {100.0, 101.0}, {});
  ASSERT_FALSE(a.is_ok());
  EXPECT_EQ(a.status().code(), Status::Code::kInsufficientData);
  EXPECT_NE(a.status().message().find("no matching stamps"), std::string::npos) << a.status().message();
  EXPECT_NE(a.status().message().find("0 .. 2 s"), std::string::npos) << a.status().message();
  EXPECT_EQ(associate({}, {1.0}, {}).status().code(), Status::Code::kInvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// Umeyama

std::vector<Vector3> random_points(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 5.0);
  std::vector<Vector3> points(static_cast<std::size_t>(n));
  for (Vector3& p : points) p = Vector3(g(rng), g(rng), g(rng));
  return points;
}

TEST(Umeyama, RecoversAKnownRigidTransform) {
  const Matrix3 R = so3_exp(Vector3(0.3, -1.2, 2.0)).toRotationMatrix();
  const Vector3 t(4.0, -2.0, 7.5);
  const auto source = random_points(50, 1);
  std::vector<Vector3> target;
  for (const Vector3& p : source) target.push_back(R * p + t);
  auto a = umeyama_alignment(source, target, false);
  ASSERT_TRUE(a.is_ok()) << a.status().to_string();
  EXPECT_LT((a->R_ref_est - R).norm(), 1e-12);
  EXPECT_LT((a->t_ref_est - t).norm(), 1e-11);
  EXPECT_EQ(a->scale, 1.0);
  EXPECT_NEAR(a->R_ref_est.determinant(), 1.0, 1e-12);
}

TEST(Umeyama, Sim3RecoversTheScale) {
  const Matrix3 R = so3_exp(Vector3(-0.7, 0.2, 0.4)).toRotationMatrix();
  const Vector3 t(-1.0, 3.0, 0.5);
  const double s = 0.37;
  const auto source = random_points(40, 2);
  std::vector<Vector3> target;
  for (const Vector3& p : source) target.push_back(s * (R * p) + t);
  auto sim3 = umeyama_alignment(source, target, true);
  ASSERT_TRUE(sim3.is_ok());
  EXPECT_NEAR(sim3->scale, s, 1e-12);
  EXPECT_LT((sim3->R_ref_est - R).norm(), 1e-12);
  EXPECT_LT((sim3->t_ref_est - t).norm(), 1e-11);
  for (std::size_t i = 0; i < source.size(); ++i) EXPECT_LT((sim3->apply(source[i]) - target[i]).norm(), 1e-11);
  // Without scale the best rigid fit leaves a residual.
  auto se3 = umeyama_alignment(source, target, false);
  ASSERT_TRUE(se3.is_ok());
  EXPECT_EQ(se3->scale, 1.0);
}

TEST(Umeyama, MirroredPointsStillGiveARotation) {
  const auto source = random_points(30, 3);
  std::vector<Vector3> target;
  for (const Vector3& p : source) target.emplace_back(p.x(), p.y(), -p.z());  // a reflection fits best
  auto a = umeyama_alignment(source, target, false);
  ASSERT_TRUE(a.is_ok());
  EXPECT_NEAR(a->R_ref_est.determinant(), 1.0, 1e-12);
}

TEST(Umeyama, DegenerateAndBadInput) {
  const std::vector<Vector3> line = {Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3(2, 0, 0), Vector3(3, 0, 0)};
  EXPECT_EQ(umeyama_alignment(line, line, false).status().code(), Status::Code::kDegenerate);
  EXPECT_EQ(umeyama_alignment({}, {}, false).status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(umeyama_alignment(line, {Vector3::Zero()}, false).status().code(), Status::Code::kInvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// Statistics, APE, RPE

TEST(ErrorStats, EvoDefinitions) {
  const ErrorStats s = compute_error_stats({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population std, as numpy
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.sse, 30.0);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(compute_error_stats({5.0, 1.0, 3.0}).median, 3.0);
  EXPECT_EQ(compute_error_stats({}).count, 0u);
}

TEST(Ape, OffsetAndRotation) {
  std::vector<Isometry3> ref, est;
  for (int i = 0; i < 10; ++i) {
    ref.push_back(pose(i, 0, 0));
    est.push_back(pose(i, 0.5, 0, 0.1));
  }
  const ApeResult ape = compute_ape(ref, est);
  EXPECT_NEAR(ape.translation.rmse, 0.5, 1e-12);
  EXPECT_NEAR(ape.translation.std, 0.0, 1e-12);
  EXPECT_NEAR(ape.rotation_deg.mean, 0.1 * 180.0 / M_PI, 1e-9);
}

TEST(RpePairs, FramesAndMetres) {
  std::vector<Isometry3> line;
  for (int i = 0; i < 35; ++i) line.push_back(pose(i, 0, 0));  // 1 m apart
  auto frames = rpe_pairs(line, {10.0, DeltaUnit::kFrames});
  ASSERT_TRUE(frames.is_ok());
  EXPECT_EQ(frames.value(), (std::vector<std::pair<std::size_t, std::size_t>>{{0, 10}, {10, 20}, {20, 30}}));
  // By path, evo's way: the first chosen index is where 10 m are reached, not pose 0.
  auto metres = rpe_pairs(line, {10.0, DeltaUnit::kMetres});
  ASSERT_TRUE(metres.is_ok());
  EXPECT_EQ(metres.value(), (std::vector<std::pair<std::size_t, std::size_t>>{{10, 20}, {20, 30}}));
  EXPECT_EQ(rpe_pairs(line, {2.5, DeltaUnit::kFrames}).status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(rpe_pairs(line, {0.0, DeltaUnit::kMetres}).status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(rpe_pairs(line, {100.0, DeltaUnit::kMetres}).status().code(), Status::Code::kInsufficientData);
}

TEST(Rpe, ConstantDriftPerStep) {
  // The estimate overshoots each 1 m step by 1 cm: over 10 frames the RPE is 10 cm.
  std::vector<Isometry3> ref, est;
  for (int i = 0; i < 31; ++i) {
    ref.push_back(pose(i, 0, 0));
    est.push_back(pose(1.01 * i, 0, 0));
  }
  auto rpe = compute_rpe(ref, est, {10.0, DeltaUnit::kFrames});
  ASSERT_TRUE(rpe.is_ok());
  EXPECT_EQ(rpe->pairs.size(), 3u);
  EXPECT_NEAR(rpe->translation.rmse, 0.1, 1e-12);
  EXPECT_NEAR(rpe->rotation_deg.max, 0.0, 1e-9);
}

TEST(Evaluate, Sim3AlignmentUndoesScaleAndFrame) {
  const auto ref = curve(60.0);
  std::vector<ReferencePose> est = ref;
  const Matrix3 R = so3_exp(Vector3(0.1, 0.2, 1.0)).toRotationMatrix();
  for (ReferencePose& p : est) {
    p.T_world_imu.translation() = 2.5 * (R * p.T_world_imu.translation()) + Vector3(5, 6, 7);
    p.T_world_imu.linear() = R * p.T_world_imu.linear();
  }
  EvalSettings settings;
  settings.align = AlignMode::kSim3;
  auto report = evaluate_trajectories(ref, est, settings);
  ASSERT_TRUE(report.is_ok()) << report.status().to_string();
  EXPECT_NEAR(report->alignment.scale, 1.0 / 2.5, 1e-9);
  EXPECT_LT(report->ape.translation.max, 1e-9);
  EXPECT_LT(report->ape.rotation_deg.max, 1e-6);
  EXPECT_EQ(report->corruption.count, 0u);
  // Unaligned, the same estimate is far off and corrupted from the start to the end.
  settings.align = AlignMode::kNone;
  auto raw = evaluate_trajectories(ref, est, settings);
  ASSERT_TRUE(raw.is_ok());
  EXPECT_GT(raw->ape.translation.min, 2.0);
  ASSERT_EQ(raw->corruption.count, 1u);
  EXPECT_FALSE(raw->corruption.episodes[0].recovered);
  EXPECT_NEAR(raw->corruption.time_corrupted_s, 60.0, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// Corruptions

TEST(Corruption, CountsEpisodesOnceAndTheirTime) {
  std::vector<double> stamps, errors;
  for (int i = 0; i <= 300; ++i) {
    const double t = 0.1 * i;
    stamps.push_back(t);
    double e = 0.5;
    if (t >= 10.0 && t < 15.0) e = 3.0 + std::sin(5.0 * t);  // wobbles between 2 and 4: still one episode
    if (t >= 15.0 && t < 20.0) e = 2.0;                      // at the threshold: not corrupted
    if (t >= 20.0 && t < 26.0) e = 5.0;
    stamps.back() = t;
    errors.push_back(e);
  }
  errors.back() = 9.0;  // a last pose beyond: an episode that never recovers
  const CorruptionResult c = count_corruptions(stamps, errors, {2.0});
  ASSERT_EQ(c.count, 3u);
  EXPECT_NEAR(c.episodes[0].start_s, 10.0, 1e-9);
  EXPECT_NEAR(c.episodes[0].end_s, 15.0, 1e-9);
  EXPECT_NEAR(c.episodes[0].peak_error_m, 4.0, 1e-2);  // sampled at 10 Hz
  EXPECT_TRUE(c.episodes[0].recovered);
  EXPECT_NEAR(c.episodes[1].start_s, 20.0, 1e-9);
  EXPECT_NEAR(c.episodes[1].end_s, 26.0, 1e-9);
  EXPECT_DOUBLE_EQ(c.episodes[1].peak_error_m, 5.0);
  EXPECT_FALSE(c.episodes[2].recovered);
  EXPECT_NEAR(c.episodes[2].end_s - c.episodes[2].start_s, 0.0, 1e-12);
  EXPECT_NEAR(c.time_corrupted_s, 11.0, 1e-9);
  EXPECT_NEAR(c.duration_s, 30.0, 1e-9);
  EXPECT_EQ(count_corruptions(stamps, errors, {10.0}).count, 0u);
}

TEST(Corruption, NoiseAroundTheThresholdIsOneEpisode) {
  // Up to 3 m and back, with +-5 cm of noise: it crosses 2 m several times on each flank.
  std::vector<double> stamps, errors;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (int i = 0; i <= 400; ++i) {
    const double t = 0.1 * i;
    stamps.push_back(t);
    errors.push_back(std::max(0.0, 3.0 - std::abs(t - 20.0) * 0.2) + noise(rng));
  }
  const CorruptionResult debounced = count_corruptions(stamps, errors, {2.0, 1.0});
  ASSERT_EQ(debounced.count, 1u);
  EXPECT_TRUE(debounced.episodes[0].recovered);
  EXPECT_NEAR(debounced.episodes[0].start_s, 15.0, 1.0);
  EXPECT_NEAR(debounced.episodes[0].end_s, 25.0, 1.0);
  const CorruptionResult immediate = count_corruptions(stamps, errors, {2.0, 0.0});
  EXPECT_GT(immediate.count, 1u);
  EXPECT_LE(immediate.time_corrupted_s, debounced.time_corrupted_s);
}

TEST(Corruption, FromTrajectoriesInTheMapFrame) {
  // The estimate drifts off by 3 m for 8 s, comes back, then leaves for good.
  const auto ref = curve(60.0);
  std::vector<ReferencePose> est = ref;
  for (ReferencePose& p : est) {
    if (p.stamp > 20.05 && p.stamp < 27.95) p.T_world_imu.translation().y() += 3.0;
    if (p.stamp > 50.05) p.T_world_imu.translation().x() += 2.0 + (p.stamp - 50.0);
  }
  auto report = evaluate_trajectories(ref, est, {});
  ASSERT_TRUE(report.is_ok());
  const CorruptionResult& c = report->corruption;
  ASSERT_EQ(c.count, 2u);
  EXPECT_NEAR(c.episodes[0].start_s, 20.1, 1e-6);
  EXPECT_NEAR(c.episodes[0].end_s, 28.0, 1e-6);
  EXPECT_TRUE(c.episodes[0].recovered);
  EXPECT_NEAR(c.episodes[1].start_s, 50.1, 1e-6);
  EXPECT_FALSE(c.episodes[1].recovered);
  EXPECT_NEAR(c.time_corrupted_s, 7.9 + 9.9, 1e-6);
  // The JSON carries the count and the time.
  const std::string json = format_eval_json(report.value());
  EXPECT_NE(json.find("\"count\": 2"), std::string::npos) << json;
  EXPECT_NE(json.find("time_corrupted_s"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Bad input

TEST(EvaluateInput, EmptyDecreasingAndNonFinite) {
  const auto ref = curve(5.0);
  auto empty = evaluate_trajectories(ref, {}, {});
  ASSERT_FALSE(empty.is_ok());
  EXPECT_NE(empty.status().message().find("estimate trajectory is empty"), std::string::npos);

  std::vector<ReferencePose> back = ref;
  std::swap(back[3].stamp, back[4].stamp);
  auto decreasing = evaluate_trajectories(ref, back, {});
  ASSERT_FALSE(decreasing.is_ok());
  EXPECT_NE(decreasing.status().message().find("decrease at pose 4"), std::string::npos) << decreasing.status().message();

  std::vector<ReferencePose> nan = ref;
  nan[2].T_world_imu.translation().x() = std::nan("");
  auto non_finite = evaluate_trajectories(nan, ref, {});
  ASSERT_FALSE(non_finite.is_ok());
  EXPECT_NE(non_finite.status().message().find("reference pose 2"), std::string::npos);

  auto disjoint = evaluate_trajectories(ref, curve(5.0, 100.0), {});
  ASSERT_FALSE(disjoint.is_ok());
  EXPECT_EQ(disjoint.status().code(), Status::Code::kInsufficientData);
}

TEST(EvaluateInput, RpeTooShortIsNotFatal) {
  const auto ref = curve(5.0);  // 5 m of path
  EvalSettings settings;
  settings.rpe = {100.0, DeltaUnit::kMetres};
  auto report = evaluate_trajectories(ref, ref, settings);
  ASSERT_TRUE(report.is_ok());
  EXPECT_FALSE(report->rpe_status.is_ok());
  EXPECT_NE(format_eval_text(report.value()).find("not computed"), std::string::npos);
}

TEST(Readers, StampsAndIntervals) {
  const fs::path dir = temp_dir();
  auto stamps = read_stamps(write_file(dir / "times.txt", "# stamps\n0.0\n0.1\n\n0.2\n"));
  ASSERT_TRUE(stamps.is_ok());
  EXPECT_EQ(stamps->size(), 3u);
  auto bad = read_stamps(write_file(dir / "bad_times.txt", "0.0\n0.1\nzero point two\n"));
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("bad_times.txt:3:"), std::string::npos) << bad.status().message();

  auto intervals = read_challenge_intervals(
      write_file(dir / "intervals.csv", "# start_s,end_s,label\n10,20,quick motion\n30.5, 35 ,blackout\n40,41,\n"));
  ASSERT_TRUE(intervals.is_ok()) << intervals.status().to_string();
  ASSERT_EQ(intervals->size(), 3u);
  EXPECT_EQ((*intervals)[0].label, "quick motion");
  EXPECT_DOUBLE_EQ((*intervals)[1].start_s, 30.5);
  EXPECT_DOUBLE_EQ((*intervals)[1].end_s, 35.0);
  EXPECT_EQ((*intervals)[2].label, "");
  auto reversed = read_challenge_intervals(write_file(dir / "rev.csv", "# h\n5,1,x\n"));
  ASSERT_FALSE(reversed.is_ok());
  EXPECT_NE(reversed.status().message().find("rev.csv:2:"), std::string::npos);
  auto missing = read_challenge_intervals((dir / "none.csv").string());
  EXPECT_EQ(missing.status().code(), Status::Code::kNotFound);
  fs::remove_all(dir);
}

TEST(Readers, MalformedTrajectoryNamesFileAndLine) {
  const fs::path dir = temp_dir();
  auto tum = read_tum(write_file(dir / "est.tum", "# t x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n0.1 0 0 zero 0 0 0 1\n"));
  ASSERT_FALSE(tum.is_ok());
  EXPECT_NE(tum.status().message().find("est.tum:3"), std::string::npos) << tum.status().message();
  // An empty file is refused, naming it; an empty trajectory given to the evaluation is named too.
  auto empty = read_tum(write_file(dir / "empty.tum", "# t x y z qx qy qz qw\n"));
  ASSERT_FALSE(empty.is_ok());
  EXPECT_NE(empty.status().message().find("empty.tum: no poses"), std::string::npos) << empty.status().message();
  auto report = evaluate_trajectories({}, curve(1.0), {});
  ASSERT_FALSE(report.is_ok());
  EXPECT_NE(report.status().message().find("reference trajectory is empty"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tether
