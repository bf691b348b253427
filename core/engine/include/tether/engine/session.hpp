// The engine's one entry point: a localization session. Every front end (`tether run`, a live
// daemon, a ROS node, a bag reader) pushes the events of its sensors in and gets back the frames
// that became ready; it never reaches into the estimator or the initializers.
//
//   auto setup = make_session_setup(pipeline, host, context, source_info);   // modules, map, settings
//   LocalizationSession session(std::move(*setup));
//   for each event:  for (const SessionFrame& f : session.add_scan(scan)) sink.write(f.output);
//   at the end:      for (const SessionFrame& f : session.finish()) ...
//
// Threading: a session is not thread-safe; one thread pushes events, in stamp order per stream
// (IMU samples in order, scans in order; the two streams may interleave as they arrive). A stream
// that jumps back in time anyway (a bag looping, a driver restarted) resets the session; a lidar
// that goes silent while the IMU runs on makes `no_scans` frames (LiveSettings). The
// modules it holds parallelize their own work (ModuleContext::num_threads).
// Ownership: the session owns its estimator, initializers and re-localization history; it shares
// the modules and the map model with whoever built them (SessionSetup holds shared_ptrs).
#pragma once

#include <tether/engine/estimator/estimator.hpp>
#include <tether/engine/estimator/global_init.hpp>
#include <tether/engine/estimator/map_footprint.hpp>
#include <tether/engine/global_init_stats.hpp>
#include <tether/engine/host.hpp>
#include <tether/factor_plugin.hpp>
#include <tether/global_localizer.hpp>
#include <tether/preprocessor.hpp>
#include <tether/registration.hpp>
#include <tether/source.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace tether {

struct PipelineSettings;

/// An operator's "you are here" (RViz's 2D Pose Estimate on /initialpose), as an AuxMeasurement:
/// value [x y z qx qy qz qw], the IMU's pose in the world; covariance 6x6 in ROS's order (x y z,
/// then rotations) or empty. With a `global:` localizer it is a search hint: the global start, or
/// a re-localization, looks within 3 sigma of its x y (at least 2 m); without one the estimator
/// restarts from the pose as given, at rest.
inline constexpr const char* kInitialPoseKind = "initial_pose";

/// An operator's "re-localize now" (a ROS service, a button), as an AuxMeasurement: value empty
/// (search the whole map) or [x y radius] (m, radius > 0); the session calls request_relocalization() with it,
/// and warns when it has no re-localization.
inline constexpr const char* kRelocalizeKind = "relocalize";

class Config;

/// How a session meets the faults of a live stream (the pipeline's `live:` section).
struct LiveSettings {
  /// [s] of IMU time without a scan, then frames say `no_scans` (one now and one every
  /// scan_timeout while it lasts); 0: never. A pause of the IMU too is not counted.
  double scan_timeout = 1.0;
  /// [s] a scan or IMU sample older than its stream's last by more than this (a bag looping, a
  /// driver restarted) resets the session: estimator, buffers and the start, as at the beginning.
  double backward_tolerance = 0.1;
};

/// Everything a session is made of. make_session_setup() fills it from a pipeline; a front end
/// may also fill it by hand.
struct SessionSetup {
  /// Preprocessing stages in order, with their instance names (for timings and messages).
  std::vector<std::pair<std::string, std::shared_ptr<Preprocessor>>> preprocess;
  /// Null: no estimator; scans are only preprocessed and every frame is `initializing`.
  std::shared_ptr<RegistrationBackend> registration;
  std::vector<std::pair<std::string, std::shared_ptr<FactorPlugin>>> plugins;
  EstimatorSettings estimator;
  /// The prior map's registration model for the estimator (null in odometry mode).
  std::shared_ptr<const TargetModel> estimator_map;
  /// The map model the global localizer refines against (also in odometry with a global start).
  std::shared_ptr<const TargetModel> map;
  std::string map_path;                           ///< the prior map's file, when there is one
  std::shared_ptr<const PointCloud> map_points;   ///< the map's points, when the footprint or a localizer needs them
  std::shared_ptr<const MapFootprint> footprint;  ///< for lost detection, or null
  std::shared_ptr<GlobalLocalizer> localizer;     ///< for the global start and re-localization, or null
  std::string localizer_name;                     ///< its module name, for messages
  /// Applied to every scan before anything else (the pipeline's extrinsics or the source's).
  Isometry3 T_imu_lidar = Isometry3::Identity();

  enum class Start {
    kNone,           ///< no initial state: frames stay `initializing`
    kPose,           ///< `initial` as given
    kFromReference,  ///< the first reference pose of the source (each scan waits for its own)
    kGlobal,         ///< gravity estimation, then global localization (`global`)
  };
  Start start = Start::kNone;
  InitialState initial;       ///< kPose: the state; every start: its velocity
  GlobalInitSettings global;  ///< kGlobal
  /// Re-localization when tracking is lost (needs a localizer and an estimator map).
  bool relocalize = false;
  GlobalInitSettings relocalize_settings;
  double relocalize_radius = 0.0;  ///< [m] searched around the lost estimate; 0: the whole map
  LiveSettings live;
};

/// Builds a session's setup from a checked pipeline: creates the preprocessing, registration,
/// factor and global modules, loads (or builds and caches) the map model, builds the footprint,
/// and resolves the start and re-localization settings. Errors name the key that caused them.
Result<SessionSetup> make_session_setup(const Config& pipeline, const ModuleHost& host, const ModuleContext& context,
                                        const SourceInfo& source);
/// The same, for a front end that has read the pipeline's core sections already
/// (read_pipeline_settings(), tether/engine/pipeline_settings.hpp): `settings` is used as given.
Result<SessionSetup> make_session_setup(const Config& pipeline, const PipelineSettings& settings, const ModuleHost& host,
                                        const ModuleContext& context, const SourceInfo& source);

/// A frame that became ready: what sinks get, and what a recorder needs to time it. A `no_scans`
/// report is one too: the last frame's pose, velocity and biases (not a new estimate; no cloud),
/// stamped with the IMU sample that found the silence.
struct SessionFrame {
  FrameOutput output;  ///< output.cloud: the scan after preprocessing, in the IMU frame; null for `no_scans`
  std::vector<std::pair<std::string, double>> stage_ms;  ///< per preprocessing stage and estimator step [ms]
};

/// What the session did so far (counters for a run's summary).
struct SessionStats {
  std::size_t frames = 0;          ///< scans that became frames
  std::size_t dropped_frames = 0;  ///< scans a stage or the estimator refused
  std::size_t points_out = 0;      ///< points after preprocessing, all frames
  std::size_t imu_samples = 0;
  // Global initialization (Start::kGlobal).
  GlobalInitStats init;
  // Re-localization.
  std::size_t relocalization_attempts = 0;
  struct Relocalization {
    double stamp = 0.0;                             ///< [s] the frame the estimator restarted from
    Isometry3 T_world_imu = Isometry3::Identity();  ///< the verified pose
  };
  std::vector<Relocalization> relocalizations;
  // Live faults (LiveSettings).
  std::size_t no_scans_reports = 0;  ///< `no_scans` frames
  std::size_t resets = 0;            ///< stamps that jumped back: the session started over
  std::vector<double> reset_stamps;  ///< [s] the stamp each reset started from
  std::size_t stale_dropped = 0;     ///< messages from before a jump back delivered after it: dropped
  std::size_t front_end_drops = 0;   ///< scans the front end dropped falling behind (Scan::dropped_before)
  EstimatorStats estimator;          ///< of the current estimator (since the last reset or re-localization)
};

/// Where the session stands.
struct SessionStatus {
  TrackingStatus tracking = TrackingStatus::kInitializing;  ///< of the last frame (or no_scans: LiveSettings)
  bool initialized = false;                                 ///< the estimator has an initial state
  std::size_t scans_waiting = 0;                            ///< for the IMU to cover their sweep, or for their reference pose
  double last_stamp = 0.0;                                  ///< [s] of the last frame
  std::size_t frames = 0;                                   ///< scans that became frames so far
  std::size_t dropped_frames = 0;                           ///< scans a stage or the estimator refused so far
  std::size_t resets = 0;                                   ///< stamps jumped back so far (SessionStats::resets)
};

class LocalizationSession {
 public:
  explicit LocalizationSession(SessionSetup setup);
  ~LocalizationSession();
  LocalizationSession(const LocalizationSession&) = delete;
  LocalizationSession& operator=(const LocalizationSession&) = delete;

  /// An IMU sample. Scans waiting for the IMU to cover their sweep may become ready, or a
  /// `no_scans` report (LiveSettings::scan_timeout). A sample older than the last by more than
  /// LiveSettings::backward_tolerance resets the session first (a warning; counted); so does a scan.
  std::vector<SessionFrame> add_imu(ImuSample sample);
  /// A scan in the LiDAR frame (the session applies T_imu_lidar). It becomes a frame now, or
  /// waits: for the IMU to cover its sweep when a stage deskews (at most 3 scans wait; the
  /// oldest goes without when the IMU stops), or for its reference pose (Start::kFromReference).
  std::vector<SessionFrame> add_scan(Scan scan);
  /// A reference pose (ground truth, for Start::kFromReference; otherwise only counted).
  std::vector<SessionFrame> add_reference(const ReferencePose& pose);
  /// An auxiliary measurement for the factor plugins; but those of kind kInitialPoseKind and
  /// kRelocalizeKind are the session's own (see there).
  void add_aux(const AuxMeasurement& measurement);
  /// End of the stream: the scans still waiting become frames with what IMU there is.
  std::vector<SessionFrame> finish();

  /// Asks for a re-localization at the next frame, searching around `hint` (or the whole map),
  /// whatever the status. A place verified twice restarts the estimator there; a failed search
  /// ends the request. An error when the session has no re-localization (no `global:` localizer,
  /// no estimator map).
  Status request_relocalization(const GlobalSearchHint& hint = GlobalSearchHint{});

  SessionStatus status() const;                         ///< cheap: fine to ask after every event
  SessionStats stats() const;                           ///< the full counters (copies the re-localization events)
  const EstimatorSettings* estimator_settings() const;  ///< null without an estimator

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tether
