// Trajectory evaluation: timestamp association, Umeyama alignment, absolute and relative pose
// errors (APE, RPE) and corruptions, with the conventions of the evo toolkit so that the
// figures agree with what `evo_ape` / `evo_rpe` print for the same files.
//
// Frames: the reference poses are T_world_ref (ground truth, the map frame for a simulated run);
// the estimate's poses are T_world_est in the estimate's own world frame. An alignment maps the
// estimate's world into the reference's: p_ref = scale * R_ref_est * p_est + t_ref_est.
// Units: metres, seconds, radians unless a name says otherwise (`_deg`).
// Threading: every function is pure and reentrant.
#pragma once

#include <tether/status.hpp>
#include <tether/types.hpp>

#include <cmath>
#include <cstddef>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace tether {

// ---------------------------------------------------------------------------------------------
// Association

struct AssociationSettings {
  double max_diff_s = 0.01;   ///< largest |t_est + est_offset_s - t_ref| accepted as a match [s] (evo: --t_max_diff)
  double est_offset_s = 0.0;  ///< added to the estimate's stamps before matching [s] (evo: --t_offset)
};

/// Matched index pairs into the reference and the estimate, in the order of the trajectory that
/// was walked (see associate()).
struct Association {
  std::vector<std::size_t> ref_indices;
  std::vector<std::size_t> est_indices;
  std::size_t size() const { return ref_indices.size(); }
};

/// evo's rule: walk the shorter trajectory (the estimate when both are equally long); for each of
/// its stamps take the nearest stamp of the other one (the first on a tie) and keep the pair when
/// the difference is at most max_diff_s. A stamp of the longer trajectory may be matched twice.
/// Fails with kInvalidArgument on an empty list or a non-finite stamp, and with
/// kInsufficientData when no stamp matches.
Result<Association> associate(const std::vector<double>& ref_stamps, const std::vector<double>& est_stamps,
                              const AssociationSettings& settings = {});

// ---------------------------------------------------------------------------------------------
// Alignment

enum class AlignMode {
  kNone = 0,  ///< errors in the frames as given (the natural choice for a map-based localizer)
  kSe3,       ///< rotation and translation (evo: -a)
  kSim3,      ///< rotation, translation and scale (evo: -as)
};

const char* to_string(AlignMode mode);
/// "none", "se3" or "sim3"; false for anything else.
bool parse_align_mode(const std::string& text, AlignMode* mode);

/// A similarity transform from the estimate's world frame to the reference's.
struct SimilarityTransform {
  Matrix3 R_ref_est = Matrix3::Identity();  ///< rotation (proper: det = +1)
  Vector3 t_ref_est = Vector3::Zero();      ///< translation [m]
  double scale = 1.0;                       ///< [-]; 1 unless estimated

  /// scale * R_ref_est * p_est + t_ref_est.
  Vector3 apply(const Vector3& p_est) const { return scale * (R_ref_est * p_est) + t_ref_est; }
  /// The pose T_world_est moved into the reference's world: translation by apply(), rotation
  /// R_ref_est * R_world_est (the rotation block is multiplied as is, never re-orthonormalized).
  Isometry3 apply(const Isometry3& T_world_est) const;
};

/// Umeyama (1991): the similarity minimizing sum_i |target_i - (s R source_i + t)|^2, with s = 1
/// unless with_scale. Fails with kInvalidArgument when the sizes differ or are zero, and with
/// kDegenerate when the cross-covariance has rank < 2 (fewer than 3 distinct, non-collinear
/// points), as evo does.
Result<SimilarityTransform> umeyama_alignment(const std::vector<Vector3>& source, const std::vector<Vector3>& target,
                                              bool with_scale);

// ---------------------------------------------------------------------------------------------
// Error statistics (evo's: population std, median of the two middle values for an even count)

struct ErrorStats {
  std::size_t count = 0;  ///< number of errors; 0 leaves every other field 0
  double rmse = 0.0;      ///< sqrt(mean(e^2)) [unit of the errors]
  double mean = 0.0;
  double median = 0.0;
  double std = 0.0;  ///< population standard deviation
  double min = 0.0;
  double max = 0.0;
  double sse = 0.0;  ///< sum of e^2 [unit^2]
};

ErrorStats compute_error_stats(const std::vector<double>& errors);

// ---------------------------------------------------------------------------------------------
// APE and RPE on associated (and aligned) poses: ref[i] and est[i] are the same instant.

struct ApeResult {
  std::vector<double> translation_m;  ///< |t_est - t_ref| per pose [m]
  std::vector<double> rotation_rad;   ///< angle of R_ref^T R_est per pose [rad]
  ErrorStats translation;             ///< of translation_m [m]
  ErrorStats rotation_deg;            ///< of rotation_rad, in degrees [deg]
};

/// Precondition: ref.size() == est.size().
ApeResult compute_ape(const std::vector<Isometry3>& T_world_ref, const std::vector<Isometry3>& T_world_est);

enum class DeltaUnit {
  kFrames = 0,  ///< every delta-th pose (evo: -u f)
  kMetres,      ///< by travelled path (evo: -u m)
};

const char* to_string(DeltaUnit unit);
/// "m" (or "metres", "meters") and "f" (or "frames"); false for anything else.
bool parse_delta_unit(const std::string& text, DeltaUnit* unit);

struct RpeSettings {
  double delta = 1.0;                   ///< spacing of the pairs, in `unit` (a whole number for frames)
  DeltaUnit unit = DeltaUnit::kFrames;  ///< evo's defaults: delta 1, frames
};

/// evo's consecutive pairs, chosen on the ESTIMATED trajectory (not the reference):
///  - frames: indices 0, d, 2d, ...; pairs of neighbours.
///  - metres: walking from pose 0, an index is chosen where the path travelled since the last
///    chosen index (or since pose 0 for the first) reaches delta; pairs of neighbouring chosen
///    indices. Pose 0 itself is not chosen.
/// Fails with kInvalidArgument for delta <= 0 (or a fractional frame count) and with
/// kInsufficientData when no pair results.
Result<std::vector<std::pair<std::size_t, std::size_t>>> rpe_pairs(const std::vector<Isometry3>& T_world_est,
                                                                   const RpeSettings& settings);

struct RpeResult {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;  ///< (i, j) into the associated poses
  std::vector<double> translation_m;  ///< |translation of E_ij| per pair [m], E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)
  std::vector<double> rotation_rad;   ///< rotation angle of E_ij per pair [rad]
  ErrorStats translation;             ///< [m]
  ErrorStats rotation_deg;            ///< [deg]
};

/// Precondition: ref.size() == est.size(). Fails as rpe_pairs() does.
Result<RpeResult> compute_rpe(const std::vector<Isometry3>& T_world_ref, const std::vector<Isometry3>& T_world_est,
                              const RpeSettings& settings);

// ---------------------------------------------------------------------------------------------
// Corruptions
//
// The paper restarts a method when it becomes corrupted and counts the restarts. Measured here
// without restarting: an estimate is corrupted from the first pose whose translation error (APE,
// after the evaluation's alignment: none by default, i.e. in the map frame) exceeds threshold_m,
// until it comes back: the first pose at or below the threshold after which no pose exceeds it
// for recovery_s (so that noise around the threshold does not count as many corruptions; the
// end of the data also confirms a return). Each episode counts once, however long it lasts; one
// that never comes back lasts until the last associated pose.

struct CorruptionSettings {
  double threshold_m = 2.0;  ///< an estimate farther than this from the reference is corrupted [m]
  double recovery_s = 1.0;   ///< it is back only once it stays within the threshold this long [s]; 0: at the first pose within
};

struct CorruptionEpisode {
  double start_s = 0.0;       ///< stamp of the first pose beyond the threshold [s]
  double end_s = 0.0;         ///< stamp of the first pose of the confirmed return, or of the last pose [s]
  double peak_error_m = 0.0;  ///< largest error during the episode [m]
  bool recovered = false;     ///< false when the estimate never came back
};

struct CorruptionResult {
  std::size_t count = 0;          ///< number of episodes (the paper's restart count)
  double time_corrupted_s = 0.0;  ///< sum of episode durations [s]
  double duration_s = 0.0;        ///< last minus first associated stamp [s]
  std::vector<CorruptionEpisode> episodes;
};

/// Precondition: stamps.size() == errors_m.size(), stamps non-decreasing.
CorruptionResult count_corruptions(const std::vector<double>& stamps, const std::vector<double>& errors_m,
                                   const CorruptionSettings& settings);

// ---------------------------------------------------------------------------------------------
// Integrity: whether the statuses told the truth about the error
//
// A status is a promise: `tracking_on_map` is never said of a pose more than on_map_error_m off,
// and a pose more than lost_error_m off is labelled `lost` within lost_within_s of passing it.
// An excursion starts at the first pose beyond lost_error_m and ends at the first one back
// within recovered_error_m; its frames from lost_within_s after its start on must be lost.

struct IntegritySettings {
  double on_map_error_m = 1.0;                           ///< tracking_on_map farther than this is a broken promise [m]
  double lost_error_m = 2.0;                             ///< farther than this must be labelled lost ... [m]
  double lost_within_s = 3.0;                            ///< ... within this long [s]
  double recovered_error_m = 0.3;                        ///< an excursion ends when the estimate is back within this [m]
  std::vector<double> bucket_edges_m = {0.3, 1.0, 2.0};  ///< error buckets: [0, e0), [e0, e1), ..., [e_last, inf) [m]
};

struct IntegrityExcursion {
  double start_s = 0.0;  ///< first pose beyond lost_error_m [s]
  double lost_s = NAN;   ///< first pose labelled lost at or after the error passed on_map_error_m, in this stretch; NaN: never
  double end_s = NAN;    ///< first pose back within recovered_error_m; NaN: never
  double peak_error_m = 0.0;
};

struct IntegrityReport {
  std::vector<double> bucket_edges_m;
  std::map<std::string, std::vector<std::size_t>> counts;  ///< per status name: frames per error bucket
  std::size_t on_map_violations = 0;                       ///< frames tracking_on_map beyond on_map_error_m
  std::size_t unflagged_frames = 0;  ///< frames of an excursion, lost_within_s after its start, not labelled lost
  double time_beyond_s = 0.0;        ///< time spent beyond lost_error_m [s]
  std::vector<IntegrityExcursion> excursions;
};

/// Precondition: the three vectors have one entry per associated pose, stamps non-decreasing.
IntegrityReport evaluate_integrity(const std::vector<double>& stamps, const std::vector<double>& errors_m,
                                   const std::vector<TrackingStatus>& statuses, const IntegritySettings& settings = {});
/// The report as a JSON object; a markdown table of it (status x error bucket).
std::string format_integrity_json(const IntegrityReport& report, int indent = 2);

// ---------------------------------------------------------------------------------------------
// Consistency: do the estimate's covariances describe its errors?
//
// Per pose, the error in the covariance's own tangent (FrameOutput::covariance: right perturbation
// [omega; v], T_ref = T_est * Exp(xi)) and its NEES, xi^T P^-1 xi. For a consistent estimator of a
// 6-DoF pose the NEES follows chi-square with 6 degrees of freedom: mean 6, and 99 % of poses
// below 16.81. A covariance 100 times too small gives a mean about 100 times too large.

struct ConsistencyGroup {
  std::size_t poses = 0;     ///< with a usable covariance (positive definite)
  double mean_nees = NAN;    ///< goal: 6 (a consistent estimator)
  double median_nees = NAN;  ///< chi-square(6)'s median is 5.35
  double inside_99 = NAN;    ///< share of poses with NEES <= 16.81, chi-square(6)'s 99 % bound
};

struct ConsistencyReport {
  ConsistencyGroup on_map;   ///< poses labelled tracking_on_map
  ConsistencyGroup off_map;  ///< tracking_off_map or degraded (odometry on the IMU and scan to scan)
  std::size_t without_covariance = 0;  ///< tracking poses whose covariance is zero or not positive definite
};

/// chi-square(6)'s 99 % quantile.
constexpr double kNees99 = 16.811893829770931;

/// One entry per associated pose in each vector. Poses initializing or lost are left out (their
/// covariance promises nothing).
ConsistencyReport evaluate_consistency(const std::vector<Isometry3>& T_world_ref, const std::vector<Isometry3>& T_world_est,
                                       const std::vector<Matrix6>& covariances, const std::vector<TrackingStatus>& statuses);
std::string format_consistency_json(const ConsistencyReport& report, int indent = 2);

// ---------------------------------------------------------------------------------------------
// The whole evaluation

struct EvalSettings {
  AssociationSettings association;
  AlignMode align = AlignMode::kNone;  ///< applied before APE, RPE and corruptions alike
  bool compute_rpe = true;             ///< false skips the RPE
  RpeSettings rpe;
  CorruptionSettings corruption;
};

struct EvalReport {
  EvalSettings settings;      ///< what produced this report
  std::size_t ref_poses = 0;  ///< poses in the reference, before association
  std::size_t est_poses = 0;  ///< poses in the estimate, before association
  double ref_start_s = 0.0;   ///< first stamp of the reference [s]
  Association association;
  std::vector<double> stamps;          ///< reference stamp of each associated pair [s]
  std::vector<Isometry3> T_world_ref;  ///< associated reference poses
  std::vector<Isometry3> T_world_est;  ///< associated estimated poses, aligned into the reference's world
  SimilarityTransform alignment;       ///< identity for AlignMode::kNone
  ApeResult ape;
  Status rpe_status;  ///< why `rpe` is empty when it is (skipped, too short for delta)
  RpeResult rpe;
  CorruptionResult corruption;
};

/// Associates, aligns, and computes APE, RPE and corruptions. Fails with kInvalidArgument on an
/// empty trajectory, a non-finite stamp or pose, or stamps that decrease (the message names the
/// trajectory and the pose index); with kInsufficientData when no stamps match; with kDegenerate
/// when the alignment is not determined. An RPE that cannot be computed does not fail the
/// evaluation: it leaves `rpe` empty and says why in `rpe_status`.
Result<EvalReport> evaluate_trajectories(const std::vector<ReferencePose>& ref, const std::vector<ReferencePose>& est,
                                         const EvalSettings& settings = {});

/// An aligned, human-readable summary (several lines, ending in a newline).
std::string format_eval_text(const EvalReport& report);
/// The summary as a JSON object (settings, association, alignment, ape, rpe, corruption).
std::string format_eval_json(const EvalReport& report, int indent = 2);

// ---------------------------------------------------------------------------------------------
// Inputs beside the trajectories, and the plot

/// Reads one stamp per line (KITTI times.txt); '#' comments and blank lines are skipped.
/// Errors name file:line.
Result<std::vector<double>> read_stamps(const std::string& path);

/// A scripted challenge (blackout, shaking, unmapped region...) of a simulated dataset.
struct ChallengeInterval {
  double start_s = 0.0;  ///< [s], on the dataset's clock
  double end_s = 0.0;    ///< [s], >= start_s
  std::string label;     ///< e.g. "blackout"
};

/// Reads a CSV of `start_s,end_s,label` lines ('#' comments, e.g. the header, and blank lines
/// skipped; the label may be empty). Errors name file:line.
Result<std::vector<ChallengeInterval>> read_challenge_intervals(const std::string& path);

struct PlotSettings {
  std::string title;                       ///< first line of the figure's title; empty: "Trajectory evaluation"
  std::string ref_label = "ground truth";  ///< legend entry of the reference
  std::string est_label = "estimate";      ///< legend entry of the estimate
  const PointCloud* map = nullptr;  ///< drawn top-down under the trajectories, in the reference's world; not owned, may be null
  std::vector<ChallengeInterval> intervals;  ///< shaded on the error-over-time panel
  std::vector<TrackingStatus>
      est_status;       ///< per associated pose (report.stamps): the estimate coloured by status; empty: one colour
  int width_px = 1400;  ///< figure width [px]; the height follows
};

/// Writes a figure of two panels: the trajectories seen from above (the plane of the two axes
/// along which the reference extends most; the map's points as a density underneath), and the
/// APE translation error over time with the corruption threshold, the corrupted episodes and the
/// challenge intervals shaded, drawn by Cairo. The format follows the extension: .png, .svg or
/// .pdf. Fails with kInvalidArgument for another extension or an empty report, kIoError when
/// writing fails.
Status write_eval_plot(const std::string& path, const EvalReport& report, const PlotSettings& settings = {});

}  // namespace tether
