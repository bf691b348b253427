// GlobalLocalizer: finds the pose of a gravity-aligned scan on the map with no prior position
// (initialization, recovery). The paper uses 2D branch-and-bound on a height slice; any 3- or
// 4-DoF method fits behind this interface, and so does a 6-DoF one (global/fpfh_ransac).
//
// Roll and pitch: the engine always hands over a gravity-aligned scan (its gravity estimate, or
// the tracker's attitude when relocalizing). A 3/4-DoF module returns hypotheses with no roll or
// pitch (a rotation about z only). A 6-DoF module returns the full rotation it found: T_world_imu
// maps the scan's frame into the map, so any roll/pitch in it is the residual tilt of the scan as
// given (small for the engine's scans, the whole tilt of a scan that was not gravity-aligned).
// The engine composes the hypothesis as a full rotation and refines all six degrees of freedom
// by registration either way, so both kinds pass through the same refinement and verification.
#pragma once

#include <tether/module.hpp>
#include <tether/types.hpp>

#include <string>
#include <vector>

namespace tether {

/// Optional prior knowledge that narrows the search.
struct GlobalSearchHint {
  bool has_position = false;
  Vector3 position = Vector3::Zero();  ///< [m] in the world frame
  double radius = 0.0;                 ///< [m] search only within this distance of `position` (xy)
};

/// One candidate pose, as found by the search (before core refines and verifies it).
struct PoseHypothesis {
  Isometry3 T_world_imu =
      Isometry3::Identity();  ///< x, y, (z), yaw found; roll/pitch: identity from a 3/4-DoF module (the scan's
                              ///< gravity alignment stands), the residual tilt found from a 6-DoF one (see the top)
  double score = 0.0;         ///< the module's own score, higher is better
  double overlap = 0.0;       ///< fraction of scan points that hit occupied map space [0, 1]
};

/// Threading: called from the pipeline thread only; may use ModuleContext::num_threads internally.
class GlobalLocalizer : public Module {
 public:
  /// Prepares the search structures for `map` (points in the world frame, z up). `cache_path`
  /// is a file prefix where the module may store what it built, keyed by its own parameters;
  /// "" disables caching. Called once, before localize().
  virtual Status set_map(const PointCloud& map, const std::string& cache_path) = 0;

  /// Searches the pose of `scan`, whose points are in a gravity-aligned frame at the IMU
  /// position (z up, roll and pitch already removed; yaw unknown). Fills `ranked` with at most
  /// `max_hypotheses` candidates, best first. Returns ok with no hypotheses when nothing
  /// matched; an error only for unusable input (an empty scan, no map).
  virtual Status localize(const PointCloud& scan, const GlobalSearchHint& hint, std::size_t max_hypotheses,
                          std::vector<PoseHypothesis>& ranked) = 0;
};

}  // namespace tether
