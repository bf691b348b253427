// Evidence for re-localization gathered over several attempts.
//
// One attempt verifies a place only by a clear margin over every other place (min_margin in the
// share of the scan on the map's surface). Where rooms repeat, the true place often leads by
// 1-4 % only, attempt after attempt, while the places behind it change: the coarse search finds
// a different look-alike each time, and most of them do not hold when looked at again.
// PlaceTracks follows each refined place from attempt to attempt through the estimator's own
// motion (a multi-hypothesis test in the spirit of a particle filter's weights): every live place
// is predicted to the next attempt and refined there again (predictions()), the hypotheses of that
// attempt are matched to the predictions, and each place adds its deficit (the attempt's best fit
// minus its own) to a sum. A place that does not refine where its prediction says is dropped: it
// held only by chance.
//
// The leader is the place with the smallest summed deficit. It is accepted once it has been seen
// in `min_attempts` attempts and every other live place trails it by at least `min_margin` in
// summed deficit. A place first seen later is counted as if it had trailed by its first deficit
// all along, so a look-alike found late (a twin room) blocks as firmly as one seen from the start.
//
// Poses are the newest frame's in the map frame; `estimate` is the lost estimator's pose of the
// same frame (its motion between attempts carries the places).
#pragma once

#include <tether/types.hpp>

#include <limits>
#include <optional>
#include <vector>

namespace tether {

struct PlaceTrackSettings {
  int min_attempts = 3;         ///< attempts the leader must have been seen in
  double min_margin = 0.1;      ///< by which every other place's summed deficit must exceed the leader's
  double match_distance = 1.0;  ///< [m] a refined place this close to a prediction continues it...
  double match_angle = 0.17;    ///< [rad] ... when also turned less than this (10 deg)
  std::size_t max_places = 8;   ///< the best this many (by summed deficit) are followed
};

/// One refined hypothesis of an attempt: its pose and fit (the share of the scan on the map's surface).
struct PlaceFit {
  Isometry3 T_world_imu = Isometry3::Identity();
  double fit = 0.0;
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
  void clear();

  std::size_t size() const { return places_.size(); }
  /// Attempts the leader has been seen in (0 without places).
  int leader_attempts() const { return places_.empty() ? 0 : places_.front().seen; }
  /// How far the next place trails the leader in summed deficit (infinite without a rival).
  double lead() const;
  /// Attempts since the last clear() when the last place was accepted.
  int last_accepted_attempts() const { return last_accepted_attempts_; }

 private:
  struct Place {
    Isometry3 found = Isometry3::Identity();     ///< refined pose at the last attempt
    Isometry3 estimate = Isometry3::Identity();  ///< the estimator's pose then
    double deficit = 0.0;                        ///< summed over the attempts (the first imputed back)
    int seen = 0;                                ///< attempts it was found in
  };

  Isometry3 predict(const Place& p, const Isometry3& estimate) const { return p.found * p.estimate.inverse() * estimate; }

  PlaceTrackSettings settings_;
  std::vector<Place> places_;  ///< the leader first
  int attempts_ = 0;           ///< since the last clear()
  int last_accepted_attempts_ = 0;
};

}  // namespace tether
