// Start-up without a prior pose (paper, "Gravity Direction Estimation" and "Global
// Localization"): the gravity initializer estimates roll, pitch, velocity and biases over the
// first window; the last frames of that window, merged in the gravity-aligned frame, go to a
// GlobalLocalizer module; each of its hypotheses is refined by 3D registration against the map
// and verified. The best verified one starts tracking.
//
// Verification: a refined hypothesis must keep `min_inlier_fraction` of the merged scan's points
// on the map (registration inliers), be pinned in both horizontal directions by the registration
// (`min_pinned_ratio`: along a featureless corridor every place fits), and beat the best hypothesis with a distinct pose (farther
// than distinct_distance or distinct_yaw) by `min_margin` in the fraction of points on the map's
// surface (a map point in the point's voxel of edge `surface_distance` or a neighbouring one),
// or with surface_distance 0 (the default) or without the map's points in the inlier fraction
// again. A registration inlier only needs a map voxel near it, and in a building most poses that
// fit keep nearly all points so; the surface test is sharper where the map is dense enough for
// its edge (a few centimetres for a depth camera's map; a sparse outdoor map leaves even the
// right pose few points on the surface). A place that looks like another (a row of identical
// buildings) is then refused rather than guessed. When nothing verifies the attempt is
// reported and repeated every `retry_interval` seconds on the window as it slides; a wrong pose
// is never handed out knowingly.
//
// The hand-off: the verified pose carries the map's roll and pitch, which registration against a
// gravity-aligned map measures far better than 2 s of IMU can (the window confuses tilt with the
// horizontal accelerometer bias, see gravity_init.hpp). The window's batch is then solved once
// more with that gravity direction held (map_gravity_sigma), so that the velocity and biases
// handed over agree with the pose rather than with the window's own tilt.
//
// Frames: clouds in the IMU frame, preprocessed, as the estimator takes them. The initial state
// is the last added frame's, in the map frame.
//
// Threading: one thread feeds it. Ownership: backend, map and localizer are borrowed.
#pragma once

#include <tether/engine/estimator/estimator.hpp>
#include <tether/engine/estimator/gravity_init.hpp>
#include <tether/global_localizer.hpp>
#include <tether/voxel_hash.hpp>

#include <chrono>
#include <deque>
#include <memory>
#include <optional>
#include <string>

namespace tether {

/// Settings of the global initialization (the pipeline's `init:` section).
struct GlobalInitSettings {
  GravityInitSettings gravity;
  double scan_span = 1.0;               ///< [s] the window's last frames merged into the scan that is searched
  std::size_t max_scan_points = 50000;  ///< that scan thinned to at most this many points (regular stride)
  std::size_t max_hypotheses = 8;       ///< asked of the localizer
  double min_inlier_fraction = 0.6;     ///< refined inliers / points below this: rejected
  double min_margin = 0.1;              ///< ... and this much above the best distinct pose (surface fraction)
  double surface_distance = 0.0;        ///< [m] voxel edge of the surface test; 0: margin on the inlier fraction
  double distinct_distance = 1.0;       ///< [m] hypotheses farther apart than this are distinct places...
  double distinct_yaw = 0.17;           ///< [rad] ... or turned more than this
  double min_pinned_ratio = 0.01;       ///< the refined pose's horizontal position information from the last
                                        ///< pinned_span seconds of frames, weakest / strongest direction, at least this:
                                        ///< a place along a featureless corridor is never verified
  double pinned_span = 2.0;             ///< [s] (earlier frames pin the merged scan, not where its odometry has drifted since)
  double retry_interval = 1.0;          ///< [s] between attempts while nothing verifies
  double map_gravity_sigma = 0.002;     ///< [rad] the verified pose's gravity direction (from the map) held this tightly
                                        ///< when the window's batch is solved again for velocity and biases; 0: keep the window's
  AlignSettings refine;                 ///< registration of each hypothesis against the map
  GlobalSearchHint hint;                ///< optional: where to look
};

/// A preprocessed frame (IMU frame) and its pose.
struct PosedCloud {
  PointCloudConstPtr cloud;
  Isometry3 T_world_imu = Isometry3::Identity();
};

/// One refined hypothesis, for the report.
struct VerifiedHypothesis {
  Isometry3 T_world_imu = Isometry3::Identity();  ///< refined pose of the last frame
  double score = 0.0;                             ///< the localizer's score
  double inlier_fraction = 0.0;                   ///< after refinement
  double cost_per_inlier = 0.0;                   ///< the refined registration cost over its inliers
  double surface_fraction = -1.0;                 ///< points on the map's surface; -1 without the map's points
  double pinned_ratio = 0.0;  ///< weakest / strongest horizontal direction of the refined position's information
                              ///< (from the last pinned_span seconds of frames)
};

/// What the last attempt did.
struct GlobalInitAttempt {
  double stamp = 0.0;                          ///< [s] of the last frame of the window
  Status status;                               ///< ok when it verified
  std::vector<VerifiedHypothesis> hypotheses;  ///< refined, best first
  double gravity_ms = 0.0, search_ms = 0.0, refine_ms = 0.0;
  double map_gravity_deg = -1.0;  ///< [deg] between the window's gravity direction and the verified pose's; -1: not compared
  ImuBias window_bias;            ///< the window's biases, before the map's gravity direction
  ImuBias bias;                   ///< handed to the estimator (with the map's gravity direction unless map_gravity_sigma is 0)
};

class GlobalInitializer {
 public:
  /// The map model must come from `backend`; `localizer` must have its map set.
  GlobalInitializer(const GlobalInitSettings& settings, const RegistrationBackend& backend,
                    std::shared_ptr<const TargetModel> map, GlobalLocalizer& localizer);
  ~GlobalInitializer();

  /// The map's points, for the surface test of the verification (optional; see the top).
  void set_map_points(const PointCloud& map);

  /// Raw IMU samples (units as the sensor gives them; see acc_scale()).
  void add_imu(const ImuSample& sample);
  /// A preprocessed frame. Returns the initial state at cloud.stamp when initialization verified
  /// with this frame, nothing otherwise (not ready yet, or the attempt failed: see last_attempt()).
  std::optional<InitialState> add_frame(const PointCloud& cloud);

  /// Re-localization after tracking was lost: the same search, refinement and verification on
  /// frames the estimator has posed (map frame; oldest first, the last is the one to place), near
  /// `hint` (none: the whole map). The estimator's roll and pitch stand in for the gravity window
  /// and its trajectory, locally right even when it has drifted off the map, for the odometry.
  /// `also_refine`: poses of the last frame in the map refined and verified with the localizer's
  /// hypotheses (places followed from earlier attempts, see engine/place_tracks.hpp).
  /// Returns the verified pose of the last frame in the map, or nothing (last_attempt() says why;
  /// its hypotheses are those refined, verified or not).
  std::optional<Isometry3> relocalize(const std::vector<PosedCloud>& frames, const GlobalSearchHint& hint,
                                      const std::vector<Isometry3>& also_refine = {});

  /// Where the next attempts of the global start look (an operator's "you are here").
  void set_hint(const GlobalSearchHint& hint) { settings_.hint = hint; }

  /// The accelerometer scale found (1 for m/s^2, g for a sensor in g), 0 before the first estimate.
  double acc_scale() const { return acc_scale_; }
  const GlobalInitAttempt& last_attempt() const { return last_; }
  const GlobalInitSettings& settings() const { return settings_; }
  std::size_t attempts() const { return attempts_; }

 private:
  std::optional<InitialState> attempt(double stamp);
  /// Search, refinement and verification of `frames` posed in a gravity-aligned frame W (the
  /// localizer's), the last of them at T_W_last. Fills last_ but its status when verified.
  /// `starts`: more starts for the refinement, as poses of the last frame in the map.
  std::optional<VerifiedHypothesis> search_and_verify(const std::vector<PosedCloud>& frames, const Isometry3& T_W_last,
                                                      const GlobalSearchHint& hint,
                                                      std::chrono::steady_clock::time_point t_search,
                                                      const std::vector<Isometry3>& starts = {});
  /// Share of `points` (last-frame coordinates) on the map's surface at pose T_world_imu.
  double surface_fraction(const std::vector<Eigen::Vector3f>& points, const Isometry3& T_world_imu) const;

  GlobalInitSettings settings_;
  const RegistrationBackend& backend_;
  std::shared_ptr<const TargetModel> map_;
  GlobalLocalizer& localizer_;
  VoxelIndex surface_;  ///< voxels of edge surface_distance that hold map points (empty: no surface test)
  GravityInitializer gravity_;
  std::deque<PointCloudConstPtr> clouds_;  ///< frames of the current window, oldest first
  double last_attempt_ = -1e300;
  double acc_scale_ = 0.0;
  std::size_t attempts_ = 0;
  GlobalInitAttempt last_;
};

}  // namespace tether
