// PlaceTracks: re-localization's evidence over attempts, on hand-made attempts shaped like those
// of indoor_kidnap (the true place leading by 1-4 %, look-alike rooms behind it).
#include <tether/engine/place_tracks.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace tether {
namespace {

Isometry3 pose(double x, double y, double yaw_deg) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Vector3::UnitZ()).toRotationMatrix();
  T.translation() = Vector3(x, y, 1.25);
  return T;
}

// The lost estimate walks 0.5 m along its x axis per attempt, turning 10 deg; a place follows it
// from `start` (the same motion in that place's frame).
struct Walk {
  Isometry3 estimate_at(int attempt) const {
    Isometry3 T = pose(20.0, 4.0, 30.0);
    for (int i = 0; i < attempt; ++i) T = T * step;
    return T;
  }
  Isometry3 place_at(const Isometry3& start, int attempt) const {
    return start * estimate_at(0).inverse() * estimate_at(attempt);
  }
  Isometry3 step = pose(0.5, 0.0, 10.0) * Eigen::Translation3d(0.0, 0.0, -1.25);
};

TEST(PlaceTracks, APlaceThatLeadsThreeAttemptsWhileItsRivalsChangeIsAccepted) {
  const Walk w;
  const Isometry3 truth = pose(34.0, 5.2, -8.0);
  PlaceTracks tracks;
  // Each attempt: the truth leads by 1-5 %, and a different look-alike comes second (the last
  // one, 5 % behind, is counted as if it had trailed so for all three: 15 %).
  const double fits[3] = {0.84, 0.84, 0.80};
  const double rivals[3] = {0.83, 0.81, 0.75};
  const Isometry3 lookalikes[3] = {pose(15.7, 22.4, -2.0), pose(35.6, 16.7, -150.0), pose(32.7, 21.6, 65.0)};
  for (int k = 0; k < 2; ++k) {
    EXPECT_FALSE(tracks.update({PlaceFit{lookalikes[k], rivals[k]}, PlaceFit{w.place_at(truth, k), fits[k]}}, w.estimate_at(k)))
        << "accepted at attempt " << k;
    EXPECT_EQ(tracks.leader_attempts(), k + 1);
  }
  const auto accepted =
      tracks.update({PlaceFit{lookalikes[2], rivals[2]}, PlaceFit{w.place_at(truth, 2), fits[2]}}, w.estimate_at(2));
  ASSERT_TRUE(accepted.has_value());
  EXPECT_LT((accepted.value().translation() - w.place_at(truth, 2).translation()).norm(), 1e-9);
  EXPECT_EQ(tracks.size(), 0u) << "cleared once accepted";
}

TEST(PlaceTracks, ATwinRoomThatHoldsAsWellIsNeverAccepted) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0), b = pose(23.3, 5.2, -8.0);  // a translated copy
  PlaceTracks tracks;
  for (int k = 0; k < 20; ++k) {
    // The two trade the lead by a point or two; each holds where its motion puts it.
    const double fa = 0.80 + 0.01 * (k % 3), fb = 0.80 + 0.01 * ((k + 1) % 3);
    const auto accepted = tracks.update({PlaceFit{w.place_at(a, k), fa}, PlaceFit{w.place_at(b, k), fb}}, w.estimate_at(k));
    ASSERT_FALSE(accepted) << "attempt " << k;
  }
  EXPECT_EQ(tracks.size(), 2u);
}

TEST(PlaceTracks, ATwinFoundLateBlocksAsIfSeenFromTheStart) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0), b = pose(23.3, 5.2, -8.0);
  PlaceTracks tracks;
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 0), 0.84}}, w.estimate_at(0)));
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 1), 0.84}}, w.estimate_at(1)));
  // The third attempt finds the twin 2 % behind: over three attempts that is 6 %, under 10 %.
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 2), 0.84}, PlaceFit{w.place_at(b, 2), 0.82}}, w.estimate_at(2)));
  EXPECT_EQ(tracks.leader_attempts(), 3);
  EXPECT_NEAR(tracks.lead(), 0.06, 1e-9);
}

TEST(PlaceTracks, APlaceThatDoesNotHoldWhereItsMotionPutsItIsDropped) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0);
  PlaceTracks tracks;
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 0), 0.84}}, w.estimate_at(0)));
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 1), 0.84}}, w.estimate_at(1)));
  // Refined 2 m from its prediction: a new place, seen once.
  Isometry3 moved = w.place_at(a, 2);
  moved.translation().x() += 2.0;
  EXPECT_FALSE(tracks.update({PlaceFit{moved, 0.84}}, w.estimate_at(2)));
  EXPECT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks.leader_attempts(), 1);
  // ... and turned 20 deg from it likewise.
  Isometry3 turned = moved * w.estimate_at(2).inverse() * w.estimate_at(3);
  turned.linear() = turned.linear() * Eigen::AngleAxisd(20.0 * M_PI / 180.0, Vector3::UnitZ()).toRotationMatrix();
  EXPECT_FALSE(tracks.update({PlaceFit{turned, 0.84}}, w.estimate_at(3)));
  EXPECT_EQ(tracks.leader_attempts(), 1);
}

TEST(PlaceTracks, TheSamePlaceFoundTwiceInOneAttemptCountsOnce) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0);
  PlaceTracks tracks;
  Isometry3 near = w.place_at(a, 0);
  near.translation().y() += 0.2;
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 0), 0.84}, PlaceFit{near, 0.83}}, w.estimate_at(0)));
  EXPECT_EQ(tracks.size(), 1u);
  // Its own duplicate is no rival: three leads and it is accepted.
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 1), 0.84}}, w.estimate_at(1)));
  EXPECT_TRUE(tracks.update({PlaceFit{w.place_at(a, 2), 0.84}}, w.estimate_at(2)));
}

TEST(PlaceTracks, OneStrongAttemptOfARivalMustBeMadeUpInTheSum) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0), b = pose(10.0, 20.0, 90.0);
  PlaceTracks tracks;
  const auto attempt = [&](int k, double fa, double fb) {
    return tracks.update({PlaceFit{w.place_at(a, k), fa}, PlaceFit{w.place_at(b, k), fb}}, w.estimate_at(k));
  };
  EXPECT_FALSE(attempt(0, 0.84, 0.80));
  EXPECT_FALSE(attempt(1, 0.84, 0.95));  // b once far ahead: b now trails by 0.04, a by 0.11
  EXPECT_FALSE(attempt(2, 0.84, 0.80));  // b leads the sum (0.08 against 0.11), not by enough
  EXPECT_NEAR(tracks.lead(), 0.03, 1e-9);
  EXPECT_FALSE(attempt(3, 0.84, 0.80));  // a ahead again, by 0.01
  EXPECT_FALSE(attempt(4, 0.84, 0.80));
  EXPECT_FALSE(attempt(5, 0.84, 0.80));
  EXPECT_TRUE(attempt(6, 0.84, 0.80));  // 0.24 - 0.11 = 0.13
  EXPECT_EQ(tracks.last_accepted_attempts(), 7);
  EXPECT_EQ(tracks.size(), 0u);
}

}  // namespace
}  // namespace tether
