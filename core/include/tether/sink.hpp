// Sink: where the estimator's output goes (trajectory files, JSON lines, maps, ROS topics).
#pragma once

#include <tether/module.hpp>
#include <tether/types.hpp>

namespace tether {

/// Receives every output frame, in order. A sink must make each frame durable as soon as it
/// is written when it writes files (flush per frame), so that an interrupted run loses nothing
/// that was already computed. An error from write() is logged and the sink is not called again.
///
/// Threading: called from the pipeline thread only.
class Sink : public Module {
 public:
  virtual Status write(const FrameOutput& frame) = 0;
  /// Whether the sink shows or records the prior map: then set_map() is called once, before the
  /// first write(), when the pipeline has a map (a live view draws it, a recording keeps it).
  virtual bool wants_map() const { return false; }
  /// The prior map's points, in the world (map) frame. Shared: a sink may keep it.
  virtual Status set_map(const PointCloudConstPtr& /*map*/) { return Status::ok(); }
  /// End of the run: flush and close. Called once; write() is not called afterwards.
  virtual Status finish() { return Status::ok(); }
};

}  // namespace tether
