// What the core sections of a pipeline say (`extrinsics`, `map`, `estimator`, `init`, `live`,
// `run`), with every default: the one place those are written. Each key of those sections is
// bound to its member here (pipeline.cpp), so that `tether check`, `tether modules` and the
// session builder read the same table.
#pragma once

#include <tether/config.hpp>
#include <tether/engine/estimator/estimator.hpp>
#include <tether/engine/estimator/global_init.hpp>
#include <tether/engine/session.hpp>
#include <tether/settings_table.hpp>
#include <tether/status.hpp>

#include <string>
#include <utility>
#include <vector>

namespace tether {

struct PipelineSettings {
  /// `extrinsics.T_imu_lidar` as written (pose_from_config()); empty: what the source says, else identity.
  std::vector<double> T_imu_lidar;

  struct Map {
    std::string path;   ///< resolved against the pipeline's folder; empty: the source's map
    bool cache = true;  ///< keep the registration model (and the localizer's) in cache files next to the map
  } map;

  EstimatorSettings estimator;  ///< `estimator:`, and `init:`'s priors on the first state
  double footprint_cell = 1.0;  ///< [m] `estimator.footprint_cell`: cells of the map's footprint, for `lost`

  struct Init {
    std::vector<double> pose;                    ///< T_world_imu as written (pose_from_config()); empty: none
    bool from_reference = false;                 ///< start from the source's first reference pose
    std::vector<double> velocity = {0, 0, 0};    ///< [m/s] in the world
    std::vector<double> hint;                    ///< global start: [x, y, radius] [m]; empty: none
    bool relocalize = true;                      ///< re-localize when lost (where a map and a localizer allow)
    double relocalize_span = 0.0;                ///< [s] merged into the scan searched; 0: global.scan_span
    double relocalize_radius = 20.0;             ///< [m] searched around the lost estimate; 0: the whole map
  } init;
  GlobalInitSettings global;  ///< `init:`'s global start keys (gravity_window, scan_span, ...)

  LiveSettings live;

  struct Run {
    int threads = 2;      ///< threads modules may use
    long max_frames = -1;  ///< stop after this many scans; -1: all
  } run;
};

/// The bound table of one core section, or null when `key` is not a core section.
const SettingsTable<PipelineSettings>* core_section_table(const std::string& key);

/// Reads every core section of a pipeline (defaults where absent). Errors name the file, line and
/// key; a pipeline that passed check_pipeline() reads without one.
Result<PipelineSettings> read_pipeline_settings(const Config& pipeline);

}  // namespace tether
