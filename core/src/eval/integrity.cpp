// Integrity: the statuses a run gave, held against its errors (eval.hpp).
#include <tether/engine/eval.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace tether {

IntegrityReport evaluate_integrity(const std::vector<double>& stamps, const std::vector<double>& errors_m,
                                   const std::vector<TrackingStatus>& statuses, const IntegritySettings& settings) {
  IntegrityReport report;
  report.bucket_edges_m = settings.bucket_edges_m;
  const std::size_t n = std::min({stamps.size(), errors_m.size(), statuses.size()});
  const std::size_t buckets = settings.bucket_edges_m.size() + 1;
  // Where the error last rose above on_map_error_m, and the first `lost` since: a lost label that
  // came before the error passed lost_error_m counts for the excursion that follows.
  double above_since = NAN, lost_since_above = NAN;
  IntegrityExcursion* open = nullptr;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = stamps[i], e = errors_m[i];
    const TrackingStatus status = statuses[i];
    const bool is_lost = status == TrackingStatus::kLost;
    std::vector<std::size_t>& row = report.counts[to_string(status)];
    row.resize(buckets, 0);
    const std::size_t bucket = static_cast<std::size_t>(
        std::upper_bound(settings.bucket_edges_m.begin(), settings.bucket_edges_m.end(), e) - settings.bucket_edges_m.begin());
    ++row[bucket];
    if (status == TrackingStatus::kTrackingOnMap && e > settings.on_map_error_m) ++report.on_map_violations;

    if (e > settings.on_map_error_m) {
      if (std::isnan(above_since)) above_since = t;
      if (is_lost && std::isnan(lost_since_above)) lost_since_above = t;
    } else {
      above_since = lost_since_above = NAN;
    }
    if (e > settings.lost_error_m) {
      if (i + 1 < n) report.time_beyond_s += stamps[i + 1] - t;
      if (open == nullptr) {
        report.excursions.push_back(IntegrityExcursion{});
        open = &report.excursions.back();
        open->start_s = t;
        open->lost_s = lost_since_above;
      }
      open->peak_error_m = std::max(open->peak_error_m, e);
      if (std::isnan(open->lost_s) && is_lost) open->lost_s = t;
      if (!is_lost && t - open->start_s > settings.lost_within_s) ++report.unflagged_frames;
    } else if (open != nullptr && e <= settings.recovered_error_m) {
      open->end_s = t;
      open = nullptr;
    }
  }
  return report;
}

std::string format_integrity_json(const IntegrityReport& report, int indent) {
  const auto number = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  nlohmann::json j;
  j["bucket_edges_m"] = report.bucket_edges_m;
  j["counts"] = report.counts;
  j["on_map_violations"] = report.on_map_violations;
  j["unflagged_frames"] = report.unflagged_frames;
  j["time_beyond_s"] = report.time_beyond_s;
  j["excursions"] = nlohmann::json::array();
  for (const IntegrityExcursion& x : report.excursions) {
    j["excursions"].push_back(
        {{"start_s", x.start_s}, {"lost_s", number(x.lost_s)}, {"end_s", number(x.end_s)}, {"peak_error_m", x.peak_error_m}});
  }
  return j.dump(indent);
}

}  // namespace tether
