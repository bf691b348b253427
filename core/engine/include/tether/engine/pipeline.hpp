// The pipeline: a YAML description of source, preprocess chain, map, registration, estimator,
// initialization, factor plugins and sinks; checked as a whole before it runs.
#pragma once

#include <tether/config.hpp>
#include <tether/engine/eval.hpp>
#include <tether/engine/global_init_stats.hpp>
#include <tether/engine/host.hpp>
#include <tether/params.hpp>
#include <tether/status.hpp>

#include <atomic>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace tether {

/// A top-level section of a pipeline file and what it holds.
struct PipelineSection {
  std::string key;  ///< "source", "preprocess", ...
  enum class Shape { kCoreParams, kModule, kModuleList } shape = Shape::kCoreParams;
  ModuleKind kind = ModuleKind::kSource;  ///< for kModule / kModuleList
  std::string module_key = "module";      ///< key that names the module ("plugin" for factors)
  bool required = false;
  ParamTable params;  ///< for kCoreParams
  std::string doc;
};

/// Every section core knows, in the order they are documented.
const std::vector<PipelineSection>& pipeline_sections();

/// Loads a pipeline file and applies `--set key=value` overrides. Malformed YAML, an unreadable
/// file or a bad override is reported in `problems` (with file and line) and gives no config.
Result<Config> load_pipeline(const std::string& path, const std::vector<std::string>& overrides,
                             std::vector<Diagnostic>& problems);

/// Validates a whole pipeline without running it: unknown sections and keys (with did-you-mean),
/// unknown modules, modules of the wrong kind, wrong types, values out of range, missing required
/// keys, missing files. Returns every problem found; empty means the pipeline is valid.
std::vector<Diagnostic> check_pipeline(const Config& pipeline, const ModuleHost& host);

/// How far a run has come, for a front end's progress display.
struct RunProgress {
  std::size_t frames = 0;                   ///< frames so far
  double data_time = 0.0;                   ///< [s] of data read so far
  std::optional<std::size_t> total_frames;  ///< what the source says it holds, when it knows
  std::optional<double> duration;           ///< [s]
  bool done = false;                        ///< the last call: the source is read (or the run stopped)
};

/// How `tether run` runs a pipeline.
struct RunOptions {
  std::string output_dir = "tether_out";  ///< summary.json and relative sink outputs go here
  long max_frames = -1;                   ///< stop after this many scans (-1: all)
  bool plot = true;                       ///< with a reference: plot.png (map, truth, estimate by status, error over time)
  std::function<void(const RunProgress&)> on_progress;  ///< after each event that made frames ready
  const std::atomic<bool>* stop = nullptr;              ///< set (by a signal handler) to end the run cleanly
};

/// Percentiles of a per-frame time series [ms].
struct TimingStats {
  double median = 0.0, p95 = 0.0, p99 = 0.0, mean = 0.0, max = 0.0;
  static TimingStats of(std::vector<double> samples);
};

/// What a run did, also written to `summary.json` in the output folder.
struct RunSummary {
  std::size_t frames = 0;          ///< scans that went through the chain
  std::size_t dropped_frames = 0;  ///< scans a stage refused
  std::size_t imu_samples = 0;
  std::size_t reference_poses = 0;
  std::size_t aux_measurements = 0;
  std::size_t points_in = 0;      ///< points read, all frames
  std::size_t points_out = 0;     ///< points after preprocessing, all frames
  double data_duration = 0.0;     ///< [s] from the first to the last event
  double wall_time = 0.0;         ///< [s]
  double real_time_factor = 0.0;  ///< data_duration / wall_time
  TimingStats preprocess_ms;
  TimingStats optimize_ms;
  TimingStats total_ms;
  TimingStats latency_ms;                       ///< from each scan's receipt to its output (FrameOutput::latency_ms)
  std::map<std::string, TimingStats> stage_ms;  ///< per preprocess instance
  std::string estimator = "none";               ///< "tight", "odometry", "decoupled", or "none" (no registration / initial state)
  std::string output_dir;
  std::map<std::string, std::size_t> status_counts;  ///< frames per tracking status (no_scans: the reports)
  // Live faults (the `live:` section).
  std::size_t resets = 0;            ///< stamps jumped back: the session started over
  std::vector<double> reset_stamps;  ///< [s] where each reset started from
  std::size_t stale_dropped = 0;     ///< messages from before a jump back, delivered after it
  std::size_t front_end_drops = 0;   ///< scans a live source dropped because the estimator was behind

  // Against the source's reference poses, when it has them (no alignment: the map frame is the reference's).
  bool evaluated = false;
  std::size_t evaluated_poses = 0;
  double ate_rmse = 0.0, ate_mean = 0.0, ate_std = 0.0, ate_median = 0.0, ate_max = 0.0;  ///< [m]
  double rotation_rmse_deg = 0.0;                                                         ///< [deg]
  std::size_t corruptions = 0;  ///< times the estimate left the reference by more than the threshold
  double time_corrupted = 0.0;  ///< [s]
  std::size_t backend_evaluations = 0;
  std::size_t marginalized_frames = 0;
  // Global initialization (no init.pose): attempts, and the time it took.
  GlobalInitStats init;
  // Re-localization after `lost` (init.relocalize).
  std::size_t relocalization_attempts = 0;
  std::size_t relocalizations = 0;  ///< attempts that verified (the estimator restarted there)
  struct Relocalization {
    double stamp = 0.0;                             ///< [s] the frame the estimator restarted from
    Isometry3 T_world_imu = Isometry3::Identity();  ///< the verified pose
    double error_m = NAN;                           ///< against the reference (NaN: no reference pose there)
  };
  std::vector<Relocalization> relocalization_events;
  std::size_t wrong_relocalizations = 0;  ///< verified more than 1 m or 5 deg from the reference
  // Integrity against the reference: did the statuses tell the truth (eval.hpp)?
  bool integrity_evaluated = false;
  IntegrityReport integrity;
  ConsistencyReport consistency;  ///< the covariances against the errors (evaluated with the integrity)
  std::string plot_path;          ///< the evaluation plot, when written

  std::string to_json() const;
};

/// Runs a checked pipeline to the end of its source (or max_frames, or `stop`): the source's
/// events go to a LocalizationSession (engine/session.hpp) and its frames to the sinks. Returns
/// the summary, or the error that stopped the run (a broken source, a module that failed to
/// configure). A stopped run still finishes its sinks and writes its summary.
Result<RunSummary> run_pipeline(const Config& pipeline, const ModuleHost& host, const RunOptions& options);

}  // namespace tether
