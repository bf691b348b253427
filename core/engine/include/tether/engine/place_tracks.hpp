// Evidence for re-localization gathered over several attempts.
//
// One attempt verifies a place only by a clear margin over every other place (min_margin, 10 %
// of the scan on the map's surface). Where rooms repeat, the true place often leads by 1-4 %
// only, attempt after attempt, while the places behind it change: the coarse search finds a
// different look-alike each time, and most of them do not hold when looked at again.
// PlaceTracks follows each refined place from attempt to attempt through the estimator's own
// motion: every live place is predicted to the next attempt and refined there again
// (predictions()), the hypotheses of that attempt are matched to the predictions, and a place
// that does not refine where its prediction says is dropped (it held only by chance).
//
// Each attempt scores the whole merged scan (every frame since the data last jumped), so an
// attempt's margin already holds the evidence of the frames before it: margins are not summed
// as if independent. A place is accepted once it has led `min_attempts` attempts in a row, each
// by at least `min_step_margin` over the best other place of that attempt (followed or new), by
// `min_total_margin` summed over the streak, and is pinned by registration in both horizontal
// directions at the last one. A twin that holds as well as the truth (within min_step_margin)
// breaks the streak at every attempt it does.
//
// Poses are the newest frame's in the map frame; `estimate` is the lost estimator's pose of the
// same frame (its motion between attempts carries the places).
#pragma once

#include <tether/types.hpp>

#include <optional>
#include <vector>

namespace tether {

struct PlaceTrackSettings {
  int min_attempts = 3;            ///< attempts in a row the leader must lead...
  double min_step_margin = 0.01;   ///< ... each by this much over the best other place (share of the scan on the surface)
  double min_total_margin = 0.05;  ///< ... and by this much summed over the streak
  double match_distance = 1.5;     ///< [m] a refined place this close to a prediction continues it...
  double match_angle = 0.35;       ///< [rad] ... when also turned less than this (20 deg: the lost estimator's
                                   ///< own motion, pulled by the map where it is not, turned 6-12 deg off in 2 s)
  double same_distance = 1.0;      ///< [m] two hypotheses of one attempt this close are one place...
  double same_angle = 0.17;        ///< [rad] ... when also turned less than this (the global start's distinct places)
  std::size_t max_places = 8;      ///< the best this many of an attempt are followed
};

/// One refined hypothesis of an attempt: its pose, its fit (the share of the scan on the map's
/// surface) and whether registration pins its horizontal position.
struct PlaceFit {
  Isometry3 T_world_imu = Isometry3::Identity();
  double fit = 0.0;
  bool pinned = true;
};

class PlaceTracks {
 public:
  explicit PlaceTracks(const PlaceTrackSettings& settings = PlaceTrackSettings{}) : settings_(settings) {}

  /// Where the live places are now, for an estimate of the newest frame `estimate` (to refine them
  /// there at the next attempt).
  std::vector<Isometry3> predictions(const Isometry3& estimate) const;

  /// One attempt's hypotheses (any order; those that failed verification left out) for the
  /// estimate `estimate`. Returns the accepted place, if any (the places are then forgotten).
  std::optional<Isometry3> update(std::vector<PlaceFit> hypotheses, const Isometry3& estimate);

  /// Forget every place (tracking restored, or the data jumped).
  void clear() { places_.clear(); }

  std::size_t size() const { return places_.size(); }
  /// Attempts in a row the current leader has led by min_step_margin (0 without places).
  int leader_streak() const { return places_.empty() ? 0 : places_.front().streak; }
  /// The leader's margin over the best other place at the last attempt (its fit without a rival).
  double last_margin() const { return last_margin_; }

 private:
  struct Place {
    Isometry3 found = Isometry3::Identity();     ///< refined pose at the last attempt
    Isometry3 estimate = Isometry3::Identity();  ///< the estimator's pose then
    int streak = 0;                              ///< attempts in a row it led by min_step_margin
    double streak_margin = 0.0;                  ///< its margins summed over the streak
  };

  Isometry3 predict(const Place& p, const Isometry3& estimate) const { return p.found * p.estimate.inverse() * estimate; }

  PlaceTrackSettings settings_;
  std::vector<Place> places_;  ///< this attempt's best first
  double last_margin_ = 0.0;
};

}  // namespace tether
