#include <tether/engine/place_tracks.hpp>

#include <algorithm>

namespace tether {

std::vector<Isometry3> PlaceTracks::predictions(const Isometry3& estimate) const {
  std::vector<Isometry3> out;
  out.reserve(places_.size());
  for (const Place& p : places_) out.push_back(predict(p, estimate));
  return out;
}

void PlaceTracks::clear() {
  places_.clear();
  attempts_ = 0;
}

double PlaceTracks::lead() const {
  return places_.size() < 2 ? std::numeric_limits<double>::infinity() : places_[1].deficit - places_[0].deficit;
}

std::optional<Isometry3> PlaceTracks::update(std::vector<PlaceFit> hypotheses, const Isometry3& estimate) {
  ++attempts_;
  std::stable_sort(hypotheses.begin(), hypotheses.end(), [](const PlaceFit& a, const PlaceFit& b) { return a.fit > b.fit; });
  const double best = hypotheses.empty() ? 0.0 : hypotheses.front().fit;
  const std::vector<Isometry3> predicted = predictions(estimate);
  std::vector<bool> matched(places_.size(), false);
  std::vector<Place> next;
  for (const PlaceFit& h : hypotheses) {
    // The nearest prediction within the tolerance continues its place; a hypothesis near a place
    // already continued this attempt (or started by it) is the same place found twice.
    std::size_t nearest = places_.size();
    double nearest_distance = std::numeric_limits<double>::infinity();
    bool duplicate = false;
    for (std::size_t i = 0; i < places_.size(); ++i) {
      const Isometry3 E = predicted[i].inverse() * h.T_world_imu;
      const double d = E.translation().norm();
      if (d > settings_.match_distance || Eigen::AngleAxisd(E.linear()).angle() > settings_.match_angle) continue;
      if (matched[i]) {
        duplicate = true;
      } else if (d < nearest_distance) {
        nearest = i;
        nearest_distance = d;
      }
    }
    for (const Place& p : next) {
      if ((p.found.translation() - h.T_world_imu.translation()).norm() <= settings_.match_distance) duplicate = true;
    }
    const double deficit = best - h.fit;
    Place place;
    if (nearest < places_.size()) {
      matched[nearest] = true;
      place = places_[nearest];
      place.deficit += deficit;
    } else if (duplicate) {
      continue;
    } else {
      place.deficit = deficit * static_cast<double>(attempts_);  // as if it had trailed so from the first attempt
    }
    place.found = h.T_world_imu;
    place.estimate = estimate;
    ++place.seen;
    next.push_back(std::move(place));
  }
  // Places that did not refine where predicted are gone; the best few are followed.
  std::stable_sort(next.begin(), next.end(), [](const Place& a, const Place& b) { return a.deficit < b.deficit; });
  if (next.size() > settings_.max_places) next.resize(settings_.max_places);
  places_ = std::move(next);
  if (places_.empty() || places_.front().seen < settings_.min_attempts || lead() < settings_.min_margin) return std::nullopt;
  const Isometry3 accepted = places_.front().found;
  last_accepted_attempts_ = attempts_;
  clear();
  return accepted;
}

}  // namespace tether
