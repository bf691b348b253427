#include "stream_guard.hpp"

#include <algorithm>

namespace tether::detail {

StreamGuard::Verdict StreamGuard::check(double stamp, double& last) {
  if (stamp >= stale_from_ && stamp <= stale_to_) return Verdict::kStale;
  if (last != kNever && stamp < last - s_.backward_tolerance) {
    restart(stamp);
    last = stamp;
    return Verdict::kJumpedBack;
  }
  last = std::max(last, stamp);
  // The new stream comes near where the old one's tail lies: from here the two cannot be told
  // apart (and the tail has long been delivered).
  if (stamp >= stale_from_ - kStaleSpan) stale_from_ = stale_to_ = kNever;
  return Verdict::kAccept;
}

void StreamGuard::restart(double stamp) {
  jumped_from_ = std::max(last_imu_, last_scan_);
  // The old stream's tail lies just before where it jumped from (the other stream's last
  // messages, delivered after the jump); the new stream starts at `stamp`, well before it.
  stale_from_ = jumped_from_ - kStaleSpan;
  stale_to_ = jumped_from_ + s_.backward_tolerance;
  if (stamp >= stale_from_ - kStaleSpan) stale_from_ = stale_to_ = kNever;  // too short a jump to tell
  last_imu_ = last_scan_ = kNever;
  silence_from_ = stamp;
  next_report_ = kNever;
  silent_ = false;
}

StreamGuard::Verdict StreamGuard::imu(double stamp) {
  const double previous = last_imu_;
  const Verdict verdict = check(stamp, last_imu_);
  // A gap of the IMU itself (the whole stream paused, as in a blackout) is not the lidar's
  // silence: the timeout starts again where the IMU resumes.
  if (verdict == Verdict::kAccept &&
      (silence_from_ == kNever || (previous != kNever && stamp - previous > s_.scan_timeout && s_.scan_timeout > 0.0))) {
    silence_from_ = stamp;
    next_report_ = kNever;
  }
  return verdict;
}

StreamGuard::Verdict StreamGuard::scan(double stamp) {
  const Verdict verdict = check(stamp, last_scan_);
  if (verdict == Verdict::kStale) return verdict;
  // A scan is stamped at its sweep's start and arrives after the IMU covered the sweep: the
  // silence counts from the IMU time it arrived at.
  silence_from_ = std::max(stamp, last_imu_);
  next_report_ = kNever;
  silent_ = false;
  return verdict;
}

bool StreamGuard::no_scans_due(double imu_stamp) {
  if (s_.scan_timeout <= 0.0 || silence_from_ == kNever) return false;
  if (imu_stamp - silence_from_ < s_.scan_timeout || imu_stamp < next_report_) return false;
  next_report_ = imu_stamp + s_.scan_timeout;
  silent_ = true;
  return true;
}

}  // namespace tether::detail
