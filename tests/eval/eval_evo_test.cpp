// tether's evaluation against the figures that evo prints for KITTI 00 (ORB-SLAM2 and S-PTAM
// estimates, ../shared/data/trajectories/evo_kitti00/reference_results.txt).
#include <tether/engine/eval.hpp>
#include <tether/io.hpp>

#include <gtest/gtest.h>

#include "common/test_data.hpp"

#include <cmath>
#include <string>

namespace tether {
namespace {

const std::string kDir = testing::shared_data("trajectories/evo_kitti00/");

std::vector<ReferencePose> load(const std::string& name) {
  auto poses = read_kitti(kDir + name);
  EXPECT_TRUE(poses.is_ok()) << poses.status().to_string();
  return poses.is_ok() ? poses.value() : std::vector<ReferencePose>{};
}

// At least 10 significant digits (evo prints 16; the issue asks for 6).
void expect_digits(double actual, double expected, const char* what) {
  EXPECT_NEAR(actual, expected, 1e-10 * std::abs(expected)) << what;
}

struct Expected {
  double rmse, mean, median, std, min, max, sse;
};

void expect_stats(const ErrorStats& s, const Expected& e) {
  expect_digits(s.rmse, e.rmse, "rmse");
  expect_digits(s.mean, e.mean, "mean");
  expect_digits(s.median, e.median, "median");
  expect_digits(s.std, e.std, "std");
  expect_digits(s.min, e.min, "min");
  expect_digits(s.max, e.max, "max");
  expect_digits(s.sse, e.sse, "sse");
}

EvalReport evaluate(const std::string& est_name, AlignMode align, double rpe_delta_m) {
  EvalSettings settings;
  settings.align = align;
  settings.rpe.delta = rpe_delta_m;
  settings.rpe.unit = DeltaUnit::kMetres;
  auto report = evaluate_trajectories(load("KITTI_00_gt.txt"), load(est_name), settings);
  EXPECT_TRUE(report.is_ok()) << report.status().to_string();
  return report.is_ok() ? report.value() : EvalReport{};
}

TEST(EvalEvo, OrbApeSe3) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("trajectories/evo_kitti00/KITTI_00_gt.txt");
  const EvalReport r = evaluate("KITTI_00_ORB.txt", AlignMode::kSe3, 10.0);
  EXPECT_EQ(r.association.size(), 4541u);
  expect_stats(r.ape.translation, {1.3034497145650266, 1.1569971285389768, 1.065624769555848, 0.6002822693968323,
                                   0.06931322021483087, 3.587949120678954, 7715.073440292808});
}

TEST(EvalEvo, SptamApeSe3) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("trajectories/evo_kitti00/KITTI_00_gt.txt");
  const EvalReport r = evaluate("KITTI_00_SPTAM.txt", AlignMode::kSe3, 10.0);
  expect_stats(r.ape.translation, {3.738487907582613, 3.4909766330848684, 3.6425846417432637, 1.3376748418045645,
                                   0.694787347406252, 7.7689774065713175, 63466.34122337722});
}

TEST(EvalEvo, OrbRpe10m) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("trajectories/evo_kitti00/KITTI_00_gt.txt");
  const EvalReport r = evaluate("KITTI_00_ORB.txt", AlignMode::kNone, 10.0);
  ASSERT_TRUE(r.rpe_status.is_ok()) << r.rpe_status.to_string();
  expect_stats(r.rpe.translation, {0.22626134329310163, 0.16901737200653275, 0.13848432516645606, 0.1504238127053164,
                                   0.025322719660754993, 1.2722090778658726, 18.07155100048597});
}

TEST(EvalEvo, SptamRpe10m) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("trajectories/evo_kitti00/KITTI_00_gt.txt");
  const EvalReport r = evaluate("KITTI_00_SPTAM.txt", AlignMode::kNone, 10.0);
  ASSERT_TRUE(r.rpe_status.is_ok()) << r.rpe_status.to_string();
  expect_stats(r.rpe.translation, {0.27607109043606004, 0.22284797909537604, 0.1783338691210611, 0.16295405851853487,
                                   0.01875232105572263, 1.2065944255781629, 27.05641267596711});
}

// The README's note: pairs chosen on the reference's path would give 0.2181 for ORB.
TEST(EvalEvo, RpePairsComeFromTheEstimate) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("trajectories/evo_kitti00/KITTI_00_gt.txt");
  const EvalReport r = evaluate("KITTI_00_ORB.txt", AlignMode::kNone, 10.0);
  auto by_reference = compute_rpe(r.T_world_est, r.T_world_ref, {10.0, DeltaUnit::kMetres});
  ASSERT_TRUE(by_reference.is_ok());
  EXPECT_NEAR(by_reference->translation.rmse, 0.2181, 5e-5);
}

}  // namespace
}  // namespace tether
