// preprocess/deskew against a known trajectory (exact and IMU-predicted) and at its edges.
#include <tether/engine/estimator/imu_motion.hpp>
#include <tether/preprocessor.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "deskew_fixture.hpp"
#include "synthetic_scan.hpp"

namespace tether {
namespace {

using test::ExactMotion;
using test::LogCapture;
using test::make_deskew;
using test::make_sweep;
using test::ShakeTrajectory;

const ShakeTrajectory kTrajectory;
constexpr double kStamp = 1000.3;  // sweep [kStamp, kStamp + 0.1)

ExactMotion exact_motion(double begin = -1e9, double end = 1e9, bool has_state = true) {
  return ExactMotion([](double t) { return kTrajectory.pose(t); }, begin, end, has_state);
}

struct Errors {
  double median = 0.0, max = 0.0;
};

// Distances of the cloud's points to the true points expressed in the IMU frame at `reference`.
Errors errors_at(const PointCloud& cloud, const std::vector<Vector3>& world, double reference) {
  const Isometry3 T_ref_world = kTrajectory.pose(reference).inverse();
  std::vector<double> d;
  for (std::size_t i = 0; i < cloud.size(); ++i) d.push_back((cloud.points[i].cast<double>() - T_ref_world * world[i]).norm());
  std::sort(d.begin(), d.end());
  return {d[d.size() / 2], d.back()};
}

PointCloud processed(Preprocessor& deskew, PointCloud cloud, const MotionPrediction* motion, Status* status = nullptr) {
  PreprocessContext context;
  context.motion = motion;
  const Status s = deskew.process(cloud, context);
  if (status)
    *status = s;
  else
    EXPECT_TRUE(s.is_ok()) << s.to_string();
  return cloud;
}

TEST(Deskew, ExactTrajectoryIsExactToFloatPrecision) {
  const auto sweep = make_sweep(kTrajectory, kStamp, 20000);
  const double first = kStamp, last = kStamp + static_cast<double>(sweep.cloud.times.back());
  const Errors raw = errors_at(sweep.cloud, sweep.world, first);
  const ExactMotion motion = exact_motion();
  struct Case {
    const char* yaml;
    double reference;
    int threads;
  };
  for (const Case& c :
       {Case{"reference: start", first, 1}, Case{"reference: end", last, 1},
        Case{"{reference: offset, offset: 0.05}", kStamp + 0.05, 1}, Case{"{reference: offset, offset: -0.02}", kStamp - 0.02, 1},
        Case{"{reference: start, time_step: 0}", first, 1}, Case{"reference: end", last, 2},
        Case{"{reference: end, time_step: 0.0005}", last, 1}}) {
    auto deskew = make_deskew(c.yaml, c.threads);
    ASSERT_TRUE(deskew) << c.yaml;
    const PointCloud out = processed(*deskew, sweep.cloud, &motion);
    ASSERT_EQ(out.size(), sweep.cloud.size());
    EXPECT_NEAR(out.stamp, c.reference, 1e-9) << c.yaml;
    const Errors e = errors_at(out, sweep.world, c.reference);
    std::printf("%-38s threads %d: median %.2e m, max %.2e m (raw at start: median %.3f m, max %.3f m)\n", c.yaml, c.threads,
                e.median, e.max, raw.median, raw.max);
    EXPECT_LT(e.max, 1e-5) << c.yaml;
    for (std::size_t i = 0; i < out.size(); i += 997) {
      // Times: the firing time, relative to the new stamp.
      EXPECT_NEAR(out.times[i], kStamp + sweep.cloud.times[i] - out.stamp, 1e-6);
      EXPECT_EQ(out.intensities[i], sweep.cloud.intensities[i]);
      EXPECT_EQ(out.rings[i], sweep.cloud.rings[i]);
    }
  }
  EXPECT_GT(raw.max, 1.0);  // the sweep is badly smeared
}

TEST(Deskew, StampAtTheSweepEnd) {
  // A source that stamps the end of the sweep: negative times. `start` still means the earliest point.
  const auto sweep = make_sweep(kTrajectory, kStamp, 5000);
  PointCloud shifted = sweep.cloud;
  shifted.stamp = kStamp + 0.1;
  for (float& t : shifted.times) t = static_cast<float>(static_cast<double>(t) - 0.1);
  const ExactMotion motion = exact_motion();
  const PointCloud out = processed(*make_deskew("reference: start"), shifted, &motion);
  EXPECT_NEAR(out.stamp, kStamp + 0.1 + shifted.times.front(), 1e-9);
  EXPECT_LT(errors_at(out, sweep.world, out.stamp).max, 1e-5);
  EXPECT_GE(*std::min_element(out.times.begin(), out.times.end()), 0.0f);
}

TEST(Deskew, ThreadsAndExactQueriesAgree) {
  // Enough points for the module to use its threads (50k a thread).
  const auto sweep = make_sweep(kTrajectory, kStamp, 120000);
  const ExactMotion motion = exact_motion();
  const PointCloud one = processed(*make_deskew(""), sweep.cloud, &motion);
  const PointCloud two = processed(*make_deskew("", 2), sweep.cloud, &motion);
  const PointCloud exact = processed(*make_deskew("time_step: 0", 2), sweep.cloud, &motion);
  double worst = 0.0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one.points[i], two.points[i]);
    worst = std::max(worst, static_cast<double>((one.points[i] - exact.points[i]).norm()));
  }
  EXPECT_LT(worst, 1e-5);
}

// The motion from ImuMotionPrediction, as the pipeline will build it: the true state at the
// previous frame and 200 Hz IMU samples of the same trajectory.
TEST(Deskew, ImuPredictionFollowsTheTrajectory) {
  const auto sweep = make_sweep(kTrajectory, kStamp, 20000);
  const auto samples = kTrajectory.imu(kStamp - 0.5, kStamp + 0.5, 200.0, 0.0013);
  const double state_stamp = kStamp - 0.1;
  ImuMotionPrediction motion;
  ASSERT_TRUE(motion.reset(samples, state_stamp, kTrajectory.state(state_stamp), {}, kStamp, kStamp + 0.1).is_ok());
  auto deskew = make_deskew("reference: start");
  const PointCloud out = processed(*deskew, sweep.cloud, &motion);
  const Errors raw = errors_at(sweep.cloud, sweep.world, kStamp);
  const Errors e = errors_at(out, sweep.world, kStamp);
  std::printf("IMU prediction (200 Hz, state 0.1 s before the sweep): median %.4f m, max %.4f m; raw median %.3f m, max %.3f m\n",
              e.median, e.max, raw.median, raw.max);
  EXPECT_LT(e.median, 0.001);
  EXPECT_LT(e.max, 0.005);
  EXPECT_LT(e.median, 0.02 * raw.median);

  // Gyro only: the rotation is right, the translation (about 2 m/s x 0.1 s) is not corrected.
  ImuMotionPrediction gyro;
  ASSERT_TRUE(gyro.reset_gyro_only(samples, Vector3::Zero(), kStamp, kStamp + 0.1).is_ok());
  const PointCloud rotated = processed(*make_deskew("before_init: gyro"), sweep.cloud, &gyro);
  const Matrix3 R_ref_world = kTrajectory.rotation(kStamp).transpose();
  double worst_rotation_only = 0.0;
  for (std::size_t i = 0; i < sweep.cloud.size(); ++i) {
    const double t = kStamp + sweep.cloud.times[i];
    const Vector3 expected = R_ref_world * kTrajectory.rotation(t) * sweep.cloud.points[i].cast<double>();
    worst_rotation_only = std::max(worst_rotation_only, (rotated.points[i].cast<double>() - expected).norm());
  }
  const Errors g = errors_at(rotated, sweep.world, kStamp);
  std::printf("gyro only: %.4f m max from the rotation-only truth; median %.4f m, max %.4f m from the full truth\n",
              worst_rotation_only, g.median, g.max);
  EXPECT_LT(worst_rotation_only, 0.005);
  EXPECT_LT(g.max, 0.35);  // at most the translation during the sweep
  EXPECT_LT(g.median, 0.2 * raw.median);
}

TEST(Deskew, WithoutMotionOrTimesFramesPassThroughWithOneWarning) {
  const auto sweep = make_sweep(kTrajectory, kStamp, 500);
  const ExactMotion motion = exact_motion();
  {
    LogCapture log;
    auto deskew = make_deskew("");
    for (int frame = 0; frame < 3; ++frame) {
      const PointCloud out = processed(*deskew, sweep.cloud, nullptr);
      EXPECT_EQ(out.points, sweep.cloud.points);
      EXPECT_EQ(out.times, sweep.cloud.times);
      EXPECT_EQ(out.stamp, sweep.cloud.stamp);
    }
    EXPECT_EQ(log.warnings(), 1) << log.text();
    EXPECT_NE(log.text().find("no motion prediction"), std::string::npos);
  }
  for (const bool all_nan : {false, true}) {
    LogCapture log;
    auto deskew = make_deskew("");
    PointCloud timeless = sweep.cloud;
    if (all_nan) {
      std::fill(timeless.times.begin(), timeless.times.end(), std::numeric_limits<float>::quiet_NaN());
    } else {
      timeless.times.clear();
    }
    for (int frame = 0; frame < 3; ++frame) {
      const PointCloud out = processed(*deskew, timeless, &motion);
      EXPECT_EQ(out.points, timeless.points);
      EXPECT_EQ(out.stamp, timeless.stamp);
      EXPECT_EQ(out.size(), timeless.size());
    }
    EXPECT_EQ(log.warnings(), 1) << log.text();
  }
}

TEST(Deskew, OneInstantSweepIsUnchanged) {
  // A global-shutter frame: every point at the stamp.
  auto sweep = make_sweep(kTrajectory, kStamp, 1000);
  std::fill(sweep.cloud.times.begin(), sweep.cloud.times.end(), 0.0f);
  const ExactMotion motion = exact_motion();
  const PointCloud out = processed(*make_deskew("reference: end"), sweep.cloud, &motion);
  EXPECT_EQ(out.stamp, kStamp);
  for (std::size_t i = 0; i < out.size(); ++i) ASSERT_LT((out.points[i] - sweep.cloud.points[i]).norm(), 1e-5f);
}

TEST(Deskew, EmptyCloudAndNanTimes) {
  const ExactMotion motion = exact_motion();
  auto deskew = make_deskew("");
  PointCloud empty;
  empty.stamp = kStamp;
  const PointCloud out = processed(*deskew, empty, &motion);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(out.stamp, kStamp);

  // Points without a finite time are removed from every channel, the others deskewed.
  auto sweep = make_sweep(kTrajectory, kStamp, 2000);
  std::vector<Vector3> world;
  PointCloud expected_channels = sweep.cloud.empty_like();
  for (std::size_t i = 0; i < sweep.cloud.size(); ++i) {
    if (i % 10 == 3) {
      sweep.cloud.times[i] = i % 20 == 3 ? std::numeric_limits<float>::quiet_NaN() : std::numeric_limits<float>::infinity();
    } else {
      expected_channels.push_back_from(sweep.cloud, i);
      world.push_back(sweep.world[i]);
    }
  }
  LogCapture log;
  for (int frame = 0; frame < 2; ++frame) {
    const PointCloud nan_out = processed(*deskew, sweep.cloud, &motion);
    ASSERT_EQ(nan_out.size(), expected_channels.size());
    ASSERT_TRUE(nan_out.consistent());
    EXPECT_EQ(nan_out.intensities, expected_channels.intensities);
    EXPECT_EQ(nan_out.rings, expected_channels.rings);
    EXPECT_LT(errors_at(nan_out, world, nan_out.stamp).max, 1e-5);
  }
  EXPECT_EQ(log.warnings(), 1) << log.text();
}

TEST(Deskew, BeforeInitializationGyroOrSkip) {
  const auto sweep = make_sweep(kTrajectory, kStamp, 2000);
  const ExactMotion gyro_only = exact_motion(-1e9, 1e9, false);
  const PointCloud skipped = processed(*make_deskew("before_init: skip"), sweep.cloud, &gyro_only);
  EXPECT_EQ(skipped.points, sweep.cloud.points);
  EXPECT_EQ(skipped.stamp, sweep.cloud.stamp);

  const PointCloud rotated = processed(*make_deskew("before_init: gyro"), sweep.cloud, &gyro_only);
  const Matrix3 R_ref_world = kTrajectory.rotation(kStamp).transpose();
  for (std::size_t i = 0; i < sweep.cloud.size(); ++i) {
    const Vector3 expected =
        R_ref_world * kTrajectory.rotation(kStamp + sweep.cloud.times[i]) * sweep.cloud.points[i].cast<double>();
    ASSERT_LT((rotated.points[i].cast<double>() - expected).norm(), 1e-5) << i;
  }
}

TEST(Deskew, BoundedExtrapolationBeyondThePrediction) {
  const auto sweep = make_sweep(kTrajectory, kStamp, 20000);
  const double last = kStamp + static_cast<double>(sweep.cloud.times.back());
  const Errors raw = errors_at(sweep.cloud, sweep.world, kStamp);
  // The prediction starts 10 ms after the sweep: those points continue its first motion.
  const ExactMotion late = exact_motion(kStamp + 0.01, 1e9);
  for (const char* yaml : {"reference: end", "reference: start"}) {
    LogCapture log;
    auto deskew = make_deskew(yaml);
    const PointCloud out = processed(*deskew, sweep.cloud, &late);
    const PointCloud again = processed(*deskew, sweep.cloud, &late);
    EXPECT_EQ(log.warnings(), 1) << log.text();
    EXPECT_NE(log.text().find("does not cover"), std::string::npos);
    const double reference = std::string(yaml) == "reference: end" ? last : kStamp;
    EXPECT_NEAR(out.stamp, reference, 1e-9);
    const Isometry3 T_ref_world = kTrajectory.pose(reference).inverse();
    double covered_worst = 0.0, extrapolated_worst = 0.0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      const double d = (out.points[i].cast<double>() - T_ref_world * sweep.world[i]).norm();
      double& worst = sweep.cloud.times[i] >= 0.01f ? covered_worst : extrapolated_worst;
      worst = std::max(worst, d);
    }
    std::printf("%s, 10 ms not covered: covered points %.2e m, extrapolated %.4f m (max; raw max %.3f m)\n", yaml, covered_worst,
                extrapolated_worst, raw.max);
    // The reference's own extrapolation error moves every point when the reference is not covered.
    EXPECT_LT(covered_worst, reference == last ? 1e-5 : 0.05) << yaml;
    EXPECT_LT(extrapolated_worst, 0.05) << yaml;
  }

  // Beyond max_extrapolation the frame is refused, naming the stamp and the uncovered span.
  const ExactMotion short_motion = exact_motion(kStamp - 1.0, kStamp + 0.07);
  auto deskew = make_deskew("{reference: start, max_extrapolation: 0.02}");
  Status status;
  processed(*deskew, sweep.cloud, &short_motion, &status);
  EXPECT_EQ(status.code(), Status::Code::kInsufficientData);
  EXPECT_NE(status.message().find("1000.300000"), std::string::npos) << status.message();
  EXPECT_NE(status.message().find("0.0300 s after"), std::string::npos) << status.message();
  EXPECT_NE(status.message().find("max_extrapolation"), std::string::npos) << status.message();

  // No coverage at all.
  const ExactMotion elsewhere = exact_motion(kStamp + 5.0, kStamp + 6.0);
  processed(*deskew, sweep.cloud, &elsewhere, &status);
  EXPECT_EQ(status.code(), Status::Code::kInsufficientData);
  EXPECT_NE(status.message().find("covers none"), std::string::npos) << status.message();
}

TEST(Deskew, ImuGapInsideTheSweepIsRefused) {
  // No IMU sample for 40 ms in the middle of the sweep, with gaps above 20 ms refused: both ends
  // of the sweep are covered, its middle is not.
  auto samples = kTrajectory.imu(kStamp - 0.5, kStamp + 0.5, 200.0, 0.0013);
  samples.erase(std::remove_if(samples.begin(), samples.end(),
                               [](const ImuSample& s) { return s.stamp > kStamp + 0.03 && s.stamp < kStamp + 0.07; }),
                samples.end());
  ImuMotionSettings settings;
  settings.max_sample_gap = 0.02;
  ImuMotionPrediction motion(settings);
  ASSERT_TRUE(motion.reset_gyro_only(samples, Vector3::Zero(), kStamp, kStamp + 0.1).is_ok());
  const auto sweep = make_sweep(kTrajectory, kStamp, 1000);
  Status status;
  processed(*make_deskew(""), sweep.cloud, &motion, &status);
  EXPECT_EQ(status.code(), Status::Code::kInsufficientData) << status.to_string();
  EXPECT_NE(status.message().find("gap"), std::string::npos) << status.message();
}

TEST(Deskew, RejectsBadParameters) {
  Status status;
  EXPECT_FALSE(make_deskew("reference: middle", 1, &status));
  EXPECT_NE(status.message().find("reference"), std::string::npos);
  EXPECT_FALSE(make_deskew("before_init: never", 1, &status));
  EXPECT_NE(status.message().find("before_init"), std::string::npos);
}

}  // namespace
}  // namespace tether
