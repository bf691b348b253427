// Source: where scans, IMU samples, reference poses and auxiliary measurements come from.
#pragma once

#include <tether/module.hpp>
#include <tether/types.hpp>

#include <optional>
#include <string>

namespace tether {

/// What a source knows about its data besides the events themselves.
struct SourceInfo {
  std::string description;               ///< one line for logs, e.g. "dataset /data/run1 (812 scans)"
  std::string map_path;                  ///< a prior map shipped with the data ("" if none)
  std::optional<Isometry3> T_imu_lidar;  ///< extrinsic known to the source (the pipeline's `extrinsics` wins)
  std::optional<double> duration;        ///< [s], when known in advance (for progress bars)
  std::optional<std::size_t> num_scans;  ///< when known in advance
};

/// Emits events in nondecreasing stamp order (IMU samples, scans, reference poses and auxiliary
/// measurements interleaved as they happened). Scans are in the lidar frame with per-point times
/// relative to the scan stamp, in seconds (the source normalizes whatever the sensor gives).
/// Sources validate their data as they read it: a malformed record ends the stream with an error
/// that names the file and line; recoverable oddities (a NaN point) are dropped, counted and
/// warned about once.
///
/// Threading: called from one thread (the pipeline's) only.
class Source : public Module {
 public:
  /// Writes the next event into `event`. Returns ok with an event, Status::Code::kEndOfStream
  /// at the regular end, or another error (and no event) when the data is broken.
  virtual Status next(Event& event) = 0;

  /// Valid after configure().
  virtual SourceInfo info() const { return {}; }
};

}  // namespace tether
