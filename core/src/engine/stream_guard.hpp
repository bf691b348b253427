// The two faults of a live stream that the session's estimator cannot see for itself: a lidar gone
// silent while the IMU runs on, and stamps that jump backwards (a bag looping, a driver restarted
// with its own clock). The guard keeps each stream's last stamp and tells the session what an
// event means; the session acts on it (session.cpp).
#pragma once

#include <tether/engine/session.hpp>

#include <limits>

namespace tether::detail {

class StreamGuard {
 public:
  enum class Verdict {
    kAccept,      ///< in order, or late by no more than backward_tolerance
    kJumpedBack,  ///< older than its stream's last by more than backward_tolerance: the guard starts over from it
    kStale,       ///< sent before a jump back and delivered after it (the other stream's tail): drop it
  };

  explicit StreamGuard(const LiveSettings& settings) : s_(settings) {}

  Verdict imu(double stamp);
  Verdict scan(double stamp);

  /// After an accepted IMU sample: a no_scans frame is due (first after scan_timeout of IMU time
  /// without a scan, then every scan_timeout while it lasts).
  bool no_scans_due(double imu_stamp);
  bool silent() const { return silent_; }             ///< since the last no_scans report, no scan came
  double silent_since() const { return silence_from_; }  ///< [s] IMU time of the last scan (or of the stream's start)

  /// [s] the latest stamp before the last jump back (for the session's warning).
  double jumped_from() const { return jumped_from_; }

 private:
  static constexpr double kNever = -std::numeric_limits<double>::infinity();
  /// How far before a jump's origin a message still counts as the old stream's tail [s]: the
  /// sweep of a scan that arrives after its IMU samples, and a transport's queue.
  static constexpr double kStaleSpan = 0.5;

  Verdict check(double stamp, double& last);
  void restart(double stamp);

  LiveSettings s_;
  double last_imu_ = kNever, last_scan_ = kNever;
  double silence_from_ = kNever;  ///< IMU time of the last scan (or of the stream's start, or of its last gap)
  double next_report_ = kNever;   ///< IMU time of the next no_scans report
  bool silent_ = false;
  // After a jump back: messages stamped in [stale_from_, stale_to_] are the old stream's tail,
  // until the new stream comes within kStaleSpan of it.
  double jumped_from_ = kNever, stale_from_ = kNever, stale_to_ = kNever;
};

}  // namespace tether::detail
