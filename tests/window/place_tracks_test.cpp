// PlaceTracks: re-localization's evidence over attempts, on hand-made attempts shaped like those
// of indoor_kidnap (the true place leading by 1-4 %, look-alike rooms behind it) and of a corridor.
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
  // Each attempt the truth leads by 1-5 %, and a different look-alike comes second.
  const double fits[3] = {0.84, 0.84, 0.80};
  const double rivals[3] = {0.83, 0.81, 0.75};
  const Isometry3 lookalikes[3] = {pose(15.7, 22.4, -2.0), pose(35.6, 16.7, -150.0), pose(32.7, 21.6, 65.0)};
  for (int k = 0; k < 2; ++k) {
    EXPECT_FALSE(tracks.update({PlaceFit{lookalikes[k], rivals[k]}, PlaceFit{w.place_at(truth, k), fits[k]}}, w.estimate_at(k)))
        << "accepted at attempt " << k;
    EXPECT_EQ(tracks.leader_streak(), k + 1);
  }
  const auto accepted =
      tracks.update({PlaceFit{lookalikes[2], rivals[2]}, PlaceFit{w.place_at(truth, 2), fits[2]}}, w.estimate_at(2));
  ASSERT_TRUE(accepted.has_value());
  EXPECT_LT((accepted.value().translation() - w.place_at(truth, 2).translation()).norm(), 1e-9);
  EXPECT_EQ(tracks.size(), 0u) << "forgotten once accepted";
}

TEST(PlaceTracks, ATwinRoomThatHoldsAsWellIsNeverAccepted) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0), b = pose(23.3, 5.2, -8.0);  // a translated copy
  PlaceTracks tracks;
  for (int k = 0; k < 20; ++k) {
    // Half a point apart, in turn or always the same way: each holds where its motion puts it.
    const double fa = 0.80 + 0.01 * (k % 3), fb = fa + (k < 10 ? (k % 2 ? 0.005 : -0.005) : -0.005);
    const auto accepted = tracks.update({PlaceFit{w.place_at(a, k), fa}, PlaceFit{w.place_at(b, k), fb}}, w.estimate_at(k));
    ASSERT_FALSE(accepted) << "attempt " << k;
    EXPECT_EQ(tracks.leader_streak(), 0);
  }
  EXPECT_EQ(tracks.size(), 2u);
}

TEST(PlaceTracks, ATwinFoundLateBreaksTheStreak) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0), b = pose(23.3, 5.2, -8.0);
  PlaceTracks tracks;
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 0), 0.84}}, w.estimate_at(0)));
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 1), 0.84}}, w.estimate_at(1)));
  EXPECT_EQ(tracks.leader_streak(), 2);
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 2), 0.84}, PlaceFit{w.place_at(b, 2), 0.835}}, w.estimate_at(2)));
  EXPECT_EQ(tracks.leader_streak(), 0);
  EXPECT_NEAR(tracks.last_margin(), 0.005, 1e-9);
}

TEST(PlaceTracks, APlaceThatDoesNotHoldWhereItsMotionPutsItIsDropped) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0);
  PlaceTracks tracks;
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 0), 0.84}}, w.estimate_at(0)));
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 1), 0.84}}, w.estimate_at(1)));
  // Refined 2 m from its prediction: a new place, its streak starts again.
  Isometry3 moved = w.place_at(a, 2);
  moved.translation().x() += 2.0;
  EXPECT_FALSE(tracks.update({PlaceFit{moved, 0.84}}, w.estimate_at(2)));
  EXPECT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks.leader_streak(), 1);
  // ... and turned 30 deg from it likewise.
  Isometry3 turned = moved * w.estimate_at(2).inverse() * w.estimate_at(3);
  turned.linear() = turned.linear() * Eigen::AngleAxisd(30.0 * M_PI / 180.0, Vector3::UnitZ()).toRotationMatrix();
  EXPECT_FALSE(tracks.update({PlaceFit{turned, 0.84}}, w.estimate_at(3)));
  EXPECT_EQ(tracks.leader_streak(), 1);
}

TEST(PlaceTracks, TheSamePlaceFoundTwiceInOneAttemptIsNoRival) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0);
  PlaceTracks tracks;
  Isometry3 near = w.place_at(a, 0);
  near.translation().y() += 0.2;
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 0), 0.84}, PlaceFit{near, 0.839}}, w.estimate_at(0)));
  EXPECT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks.leader_streak(), 1);
  EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, 1), 0.84}}, w.estimate_at(1)));
  EXPECT_TRUE(tracks.update({PlaceFit{w.place_at(a, 2), 0.84}}, w.estimate_at(2)));
}

TEST(PlaceTracks, APlaceNotPinnedAlongACorridorIsNotAccepted) {
  const Walk w;
  const Isometry3 a = pose(20.0, 11.0, 0.0);
  PlaceTracks tracks;
  for (int k = 0; k < 6; ++k) {
    ASSERT_FALSE(tracks.update({PlaceFit{w.place_at(a, k), 0.85, false}}, w.estimate_at(k))) << "attempt " << k;
  }
  EXPECT_TRUE(tracks.update({PlaceFit{w.place_at(a, 6), 0.85, true}}, w.estimate_at(6))) << "pinned at last (the lobby)";
}

TEST(PlaceTracks, LosingTheLeadStartsTheStreakAgain) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0), b = pose(10.0, 20.0, 90.0);
  PlaceTracks tracks;
  const auto attempt = [&](int k, double fa, double fb) {
    return tracks.update({PlaceFit{w.place_at(a, k), fa}, PlaceFit{w.place_at(b, k), fb}}, w.estimate_at(k));
  };
  EXPECT_FALSE(attempt(0, 0.84, 0.80));
  EXPECT_FALSE(attempt(1, 0.84, 0.80));
  EXPECT_FALSE(attempt(2, 0.80, 0.84));  // b leads once
  EXPECT_EQ(tracks.leader_streak(), 1);
  EXPECT_FALSE(attempt(3, 0.84, 0.80));
  EXPECT_FALSE(attempt(4, 0.84, 0.80));
  EXPECT_TRUE(attempt(5, 0.84, 0.80));
}

TEST(PlaceTracks, SmallMarginsMustAddUp) {
  const Walk w;
  const Isometry3 a = pose(34.0, 5.2, -8.0), b = pose(10.0, 20.0, 90.0);
  PlaceTracks tracks;
  // Three leads of 1.2 % (3.6 % in all, 5 % needed), then a fourth and fifth.
  for (int k = 0; k < 4; ++k) {
    EXPECT_FALSE(tracks.update({PlaceFit{w.place_at(a, k), 0.812}, PlaceFit{w.place_at(b, k), 0.80}}, w.estimate_at(k)));
  }
  EXPECT_TRUE(tracks.update({PlaceFit{w.place_at(a, 4), 0.812}, PlaceFit{w.place_at(b, 4), 0.80}}, w.estimate_at(4)));
}

}  // namespace
}  // namespace tether
