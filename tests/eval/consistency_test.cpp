// Consistency: NEES of pose errors drawn from the very covariance that is reported follows
// chi-square(6); a covariance too small or a convention mixed up shows.
#include <tether/engine/eval.hpp>
#include <tether/lie.hpp>

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace tether {
namespace {

struct Poses {
  std::vector<Isometry3> ref, est;
  std::vector<Matrix6> cov;
  std::vector<TrackingStatus> statuses;
};

/// `n` poses along a curve; the truth is the estimate moved by xi ~ N(0, P) on the right, with P
/// correlated and of mixed scales (mrad and cm). `reported` scales the covariance the run reports.
Poses draw(int n, double reported, TrackingStatus status) {
  Matrix6 A = Matrix6::Zero();
  A.diagonal() << 2e-3, 1e-3, 4e-3, 0.05, 0.02, 0.01;
  A(3, 1) = 0.01;  // position along x correlated with pitch
  A(0, 2) = 1e-3;
  const Matrix6 P = A * A.transpose();
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  Poses run;
  for (int i = 0; i < n; ++i) {
    Isometry3 T = Isometry3::Identity();
    T.linear() = so3_exp(Vector3(0.0, 0.0, 0.01 * i)).toRotationMatrix();
    T.translation() = Vector3(0.5 * i, std::sin(0.1 * i), 1.0);
    Vector6 z;
    for (int k = 0; k < 6; ++k) z[k] = normal(rng);
    run.est.push_back(T);
    run.ref.push_back(T * se3_exp(A * z));
    run.cov.push_back(reported * P);
    run.statuses.push_back(status);
  }
  return run;
}

TEST(Consistency, ErrorsDrawnFromTheCovarianceGiveChiSquareSix) {
  const Poses run = draw(4000, 1.0, TrackingStatus::kTrackingOnMap);
  const ConsistencyReport r = evaluate_consistency(run.ref, run.est, run.cov, run.statuses);
  EXPECT_EQ(r.on_map.poses, 4000u);
  EXPECT_EQ(r.off_map.poses, 0u);
  EXPECT_NEAR(r.on_map.mean_nees, 6.0, 0.25);  // the mean of 4000 draws: sd 3.46 / sqrt(4000) = 0.055
  EXPECT_NEAR(r.on_map.median_nees, 5.35, 0.3);
  EXPECT_NEAR(r.on_map.inside_99, 0.99, 0.006);
}

TEST(Consistency, ACovarianceTooSmallShows) {
  const Poses run = draw(1000, 0.01, TrackingStatus::kDegraded);  // sigmas 10 times too small
  const ConsistencyReport r = evaluate_consistency(run.ref, run.est, run.cov, run.statuses);
  EXPECT_EQ(r.off_map.poses, 1000u);
  EXPECT_NEAR(r.off_map.mean_nees, 600.0, 60.0);
  EXPECT_LT(r.off_map.inside_99, 0.1);
}

TEST(Consistency, UnknownCovariancesAndUntrackedPosesAreLeftOut) {
  Poses run = draw(10, 1.0, TrackingStatus::kTrackingOnMap);
  run.cov[0].setZero();                             // unknown
  run.cov[1] = -run.cov[1];                         // not positive definite
  run.statuses[2] = TrackingStatus::kLost;          // promises nothing
  run.statuses[3] = TrackingStatus::kInitializing;  // no pose yet
  run.statuses[4] = TrackingStatus::kTrackingOffMap;
  const ConsistencyReport r = evaluate_consistency(run.ref, run.est, run.cov, run.statuses);
  EXPECT_EQ(r.without_covariance, 2u);
  EXPECT_EQ(r.on_map.poses, 5u);
  EXPECT_EQ(r.off_map.poses, 1u);
}

}  // namespace
}  // namespace tether
