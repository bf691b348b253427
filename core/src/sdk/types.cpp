#include <tether/types.hpp>

namespace tether {

void PointCloud::clear() {
  points.clear();
  times.clear();
  intensities.clear();
  rings.clear();
}

void PointCloud::reserve(std::size_t n) {
  points.reserve(n);
  if (has_times()) times.reserve(n);
  if (has_intensities()) intensities.reserve(n);
  if (has_rings()) rings.reserve(n);
}

void PointCloud::push_back_from(const PointCloud& other, std::size_t i) {
  points.push_back(other.points[i]);
  if (other.has_times()) times.push_back(other.times[i]);
  if (other.has_intensities()) intensities.push_back(other.intensities[i]);
  if (other.has_rings()) rings.push_back(other.rings[i]);
}

PointCloud PointCloud::empty_like() const {
  PointCloud out;
  out.stamp = stamp;
  return out;
}

bool PointCloud::consistent() const {
  const std::size_t n = points.size();
  return (times.empty() || times.size() == n) && (intensities.empty() || intensities.size() == n) &&
         (rings.empty() || rings.size() == n);
}

double stamp_of(const Event& event) {
  struct Visitor {
    double operator()(const ImuSample& e) const { return e.stamp; }
    double operator()(const Scan& e) const { return e.cloud ? e.cloud->stamp : 0.0; }
    double operator()(const ReferencePose& e) const { return e.stamp; }
    double operator()(const AuxMeasurement& e) const { return e.stamp; }
  };
  return std::visit(Visitor{}, event);
}

const char* to_string(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kInitializing: return "initializing";
    case TrackingStatus::kTrackingOnMap: return "tracking_on_map";
    case TrackingStatus::kTrackingOffMap: return "tracking_off_map";
    case TrackingStatus::kDegraded: return "degraded";
    case TrackingStatus::kLost: return "lost";
    case TrackingStatus::kNoScans: return "no_scans";
  }
  return "unknown";
}

double stamp_from_ns(std::int64_t ns) {
  std::int64_t sec = ns / 1000000000;
  std::int64_t nsec = ns % 1000000000;
  if (nsec < 0) {
    nsec += 1000000000;
    sec -= 1;
  }
  return static_cast<double>(sec) + 1e-9 * static_cast<double>(nsec);
}

}  // namespace tether
