// Consistency: the estimate's covariances held against its errors (eval.hpp).
#include <tether/engine/eval.hpp>
#include <tether/lie.hpp>

#include <nlohmann/json.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>

namespace tether {
namespace {

ConsistencyGroup summarize(std::vector<double> nees) {
  ConsistencyGroup g;
  g.poses = nees.size();
  if (nees.empty()) return g;
  double sum = 0.0;
  std::size_t inside = 0;
  for (double x : nees) {
    sum += x;
    inside += x <= kNees99;
  }
  g.mean_nees = sum / static_cast<double>(nees.size());
  g.inside_99 = static_cast<double>(inside) / static_cast<double>(nees.size());
  const auto mid = nees.begin() + static_cast<std::ptrdiff_t>(nees.size() / 2);
  std::nth_element(nees.begin(), mid, nees.end());
  g.median_nees = *mid;
  return g;
}

}  // namespace

ConsistencyReport evaluate_consistency(const std::vector<Isometry3>& T_world_ref, const std::vector<Isometry3>& T_world_est,
                                       const std::vector<Matrix6>& covariances, const std::vector<TrackingStatus>& statuses) {
  ConsistencyReport report;
  std::vector<double> on_map, off_map;
  const std::size_t n = std::min({T_world_ref.size(), T_world_est.size(), covariances.size(), statuses.size()});
  for (std::size_t i = 0; i < n; ++i) {
    const TrackingStatus status = statuses[i];
    const bool on = status == TrackingStatus::kTrackingOnMap;
    if (!on && status != TrackingStatus::kTrackingOffMap && status != TrackingStatus::kDegraded) continue;
    const Eigen::LDLT<Matrix6> ldlt(covariances[i]);
    if (covariances[i].isZero(0.0) || ldlt.info() != Eigen::Success || !ldlt.isPositive() ||
        (ldlt.vectorD().array() <= 0.0).any()) {
      ++report.without_covariance;
      continue;
    }
    const Vector6 xi = se3_log(T_world_est[i].inverse() * T_world_ref[i]);
    const double nees = xi.dot(ldlt.solve(xi));
    (on ? on_map : off_map).push_back(nees);
  }
  report.on_map = summarize(std::move(on_map));
  report.off_map = summarize(std::move(off_map));
  return report;
}

std::string format_consistency_json(const ConsistencyReport& report, int indent) {
  const auto number = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  const auto group = [&](const ConsistencyGroup& g) {
    return nlohmann::json{
        {"poses", g.poses}, {"mean_nees", number(g.mean_nees)}, {"median_nees", number(g.median_nees)}, {"inside_99", number(g.inside_99)}};
  };
  nlohmann::json j;
  j["on_map"] = group(report.on_map);
  j["off_map"] = group(report.off_map);
  j["without_covariance"] = report.without_covariance;
  j["nees_99_bound"] = kNees99;
  return j.dump(indent);
}

}  // namespace tether
