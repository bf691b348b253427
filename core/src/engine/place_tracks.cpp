#include <tether/engine/place_tracks.hpp>

#include <algorithm>
#include <limits>

namespace tether {

std::vector<Isometry3> PlaceTracks::predictions(const Isometry3& estimate) const {
  std::vector<Isometry3> out;
  out.reserve(places_.size());
  for (const Place& p : places_) out.push_back(predict(p, estimate));
  return out;
}

std::optional<Isometry3> PlaceTracks::update(std::vector<PlaceFit> hypotheses, const Isometry3& estimate) {
  std::stable_sort(hypotheses.begin(), hypotheses.end(), [](const PlaceFit& a, const PlaceFit& b) { return a.fit > b.fit; });
  const std::vector<Isometry3> predicted = predictions(estimate);
  const bool had_leader = !places_.empty();
  std::vector<bool> matched(places_.size(), false);
  std::vector<Place> next;
  std::vector<double> fits;  // of next's places
  bool leader_pinned = false;
  for (const PlaceFit& h : hypotheses) {
    // A hypothesis near a place this attempt already has (continued or new) is that place found
    // again; otherwise the nearest prediction within the tolerance continues its place.
    bool duplicate = false;
    for (const Place& p : next) {
      const Isometry3 E = p.found.inverse() * h.T_world_imu;
      duplicate = duplicate || (E.translation().norm() <= settings_.same_distance &&
                                Eigen::AngleAxisd(E.linear()).angle() <= settings_.same_angle);
    }
    if (duplicate) continue;
    std::size_t nearest = places_.size();
    double nearest_distance = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < places_.size(); ++i) {
      if (matched[i]) continue;
      const Isometry3 E = predicted[i].inverse() * h.T_world_imu;
      const double d = E.translation().norm();
      if (d > settings_.match_distance || Eigen::AngleAxisd(E.linear()).angle() > settings_.match_angle) continue;
      if (d < nearest_distance) {
        nearest = i;
        nearest_distance = d;
      }
    }
    Place place;
    if (nearest < places_.size()) {
      matched[nearest] = true;
      place = places_[nearest];
      // It led the last attempt only if it was first then; a place that led earlier and was
      // overtaken starts again.
      if (!(had_leader && nearest == 0)) place.streak = 0, place.streak_margin = 0.0;
    }
    if (next.empty()) leader_pinned = h.pinned;
    place.found = h.T_world_imu;
    place.estimate = estimate;
    next.push_back(std::move(place));
    fits.push_back(h.fit);
  }
  if (next.size() > settings_.max_places) {
    next.resize(settings_.max_places);
    fits.resize(settings_.max_places);
  }
  places_ = std::move(next);
  if (places_.empty()) return std::nullopt;
  // The leader of this attempt: its margin over the best other place.
  Place& a = places_.front();
  last_margin_ = fits.size() > 1 ? fits[0] - fits[1] : fits[0];
  for (std::size_t i = 1; i < places_.size(); ++i) places_[i].streak = 0, places_[i].streak_margin = 0.0;
  if (last_margin_ < settings_.min_step_margin) {
    a.streak = 0;
    a.streak_margin = 0.0;
    return std::nullopt;
  }
  ++a.streak;
  a.streak_margin += last_margin_;
  if (a.streak < settings_.min_attempts || a.streak_margin < settings_.min_total_margin || !leader_pinned) return std::nullopt;
  const Isometry3 accepted = a.found;
  clear();
  return accepted;
}

}  // namespace tether
