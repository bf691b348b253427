// Association, Umeyama alignment, APE, RPE and corruptions (see tether/engine/eval.hpp). The
// conventions are evo's, down to which pose pairs the RPE takes, so that the figures agree.
#include <tether/engine/eval.hpp>
#include <tether/lie.hpp>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

namespace tether {
namespace {

Status invalid(std::string message) { return Status::error(Status::Code::kInvalidArgument, std::move(message)); }

std::string format_number(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.9g", value);
  return buffer;
}

bool is_sorted_non_decreasing(const std::vector<double>& values) {
  for (std::size_t i = 1; i < values.size(); ++i) {
    if (values[i] < values[i - 1]) return false;
  }
  return true;
}

// The index of the smallest |stamps[k] - query|, the first one on a tie (numpy's argmin).
std::size_t nearest_index(const std::vector<double>& stamps, bool sorted, double query) {
  if (!sorted) {
    std::size_t best = 0;
    double best_diff = std::abs(stamps[0] - query);
    for (std::size_t k = 1; k < stamps.size(); ++k) {
      const double diff = std::abs(stamps[k] - query);
      if (diff < best_diff) {
        best = k;
        best_diff = diff;
      }
    }
    return best;
  }
  // Sorted: |stamps - query| falls, then rises, so the minimum is next to the crossing.
  const auto upper = std::lower_bound(stamps.begin(), stamps.end(), query);
  std::size_t best = static_cast<std::size_t>(upper - stamps.begin());
  if (best == stamps.size() || (best > 0 && std::abs(stamps[best - 1] - query) <= std::abs(stamps[best] - query))) {
    best = best == 0 ? 0 : best - 1;
  }
  const double best_diff = std::abs(stamps[best] - query);
  while (best > 0 && std::abs(stamps[best - 1] - query) == best_diff) --best;
  return best;
}

double rotation_angle_of(const Matrix3& R) { return so3_log(R).norm(); }

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::vector<double> to_degrees(const std::vector<double>& radians) {
  std::vector<double> degrees(radians.size());
  for (std::size_t i = 0; i < radians.size(); ++i) degrees[i] = radians[i] * kRadToDeg;
  return degrees;
}

bool pose_is_finite(const Isometry3& T) { return T.matrix().topRows<3>().allFinite(); }

Status check_trajectory(const std::vector<ReferencePose>& poses, const char* name) {
  if (poses.empty()) return invalid(std::string("the ") + name + " trajectory is empty");
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (!std::isfinite(poses[i].stamp))
      return invalid(std::string(name) + " pose " + std::to_string(i) + ": the stamp is not finite");
    if (!pose_is_finite(poses[i].T_world_imu))
      return invalid(std::string(name) + " pose " + std::to_string(i) + ": the pose is not finite");
    if (i > 0 && poses[i].stamp < poses[i - 1].stamp) {
      return invalid(std::string("the stamps of the ") + name + " decrease at pose " + std::to_string(i) + " (" +
                     format_number(poses[i].stamp) + " s after " + format_number(poses[i - 1].stamp) + " s)");
    }
  }
  return Status::ok();
}

}  // namespace

// ---------------------------------------------------------------------------------------------

Result<Association> associate(const std::vector<double>& ref_stamps, const std::vector<double>& est_stamps,
                              const AssociationSettings& settings) {
  if (ref_stamps.empty()) return invalid("associate: the reference has no stamps");
  if (est_stamps.empty()) return invalid("associate: the estimate has no stamps");
  for (double t : ref_stamps) {
    if (!std::isfinite(t)) return invalid("associate: a reference stamp is not finite");
  }
  for (double t : est_stamps) {
    if (!std::isfinite(t)) return invalid("associate: an estimated stamp is not finite");
  }
  if (!(settings.max_diff_s >= 0.0))
    return invalid("associate: max_diff_s must be >= 0, got " + format_number(settings.max_diff_s));

  // As evo does: walk the shorter list, search the longer one; the offset goes onto the longer
  // one's stamps (negated when that is the reference).
  const bool est_longer = est_stamps.size() > ref_stamps.size();
  const std::vector<double>& walked = est_longer ? ref_stamps : est_stamps;
  std::vector<double> searched = est_longer ? est_stamps : ref_stamps;
  const double offset = est_longer ? settings.est_offset_s : -settings.est_offset_s;
  for (double& t : searched) t += offset;
  const bool sorted = is_sorted_non_decreasing(searched);

  Association association;
  for (std::size_t i = 0; i < walked.size(); ++i) {
    const std::size_t k = nearest_index(searched, sorted, walked[i]);
    if (std::abs(searched[k] - walked[i]) <= settings.max_diff_s) {
      association.ref_indices.push_back(est_longer ? i : k);
      association.est_indices.push_back(est_longer ? k : i);
    }
  }
  if (association.size() == 0) {
    return Status::error(Status::Code::kInsufficientData,
                         "no matching stamps between the reference (" + format_number(ref_stamps.front()) + " .. " +
                             format_number(ref_stamps.back()) + " s) and the estimate (" + format_number(est_stamps.front()) +
                             " .. " + format_number(est_stamps.back()) + " s) within " + format_number(settings.max_diff_s) +
                             " s (offset " + format_number(settings.est_offset_s) + " s)");
  }
  return association;
}

// ---------------------------------------------------------------------------------------------

const char* to_string(AlignMode mode) {
  switch (mode) {
    case AlignMode::kNone: return "none";
    case AlignMode::kSe3: return "se3";
    case AlignMode::kSim3: return "sim3";
  }
  return "unknown";
}

bool parse_align_mode(const std::string& text, AlignMode* mode) {
  if (text == "none")
    *mode = AlignMode::kNone;
  else if (text == "se3")
    *mode = AlignMode::kSe3;
  else if (text == "sim3")
    *mode = AlignMode::kSim3;
  else
    return false;
  return true;
}

Isometry3 SimilarityTransform::apply(const Isometry3& T_world_est) const {
  Isometry3 T_ref_est_pose;
  T_ref_est_pose.matrix().setIdentity();
  T_ref_est_pose.linear() = R_ref_est * T_world_est.linear();
  T_ref_est_pose.translation() = apply(Vector3(T_world_est.translation()));
  return T_ref_est_pose;
}

Result<SimilarityTransform> umeyama_alignment(const std::vector<Vector3>& source, const std::vector<Vector3>& target,
                                              bool with_scale) {
  if (source.size() != target.size()) {
    return invalid("umeyama: " + std::to_string(source.size()) + " source points but " + std::to_string(target.size()) +
                   " target points");
  }
  if (source.empty()) return invalid("umeyama: no points");
  const Eigen::Map<const Eigen::Matrix3Xd> from(source.front().data(), 3, static_cast<Eigen::Index>(source.size()));
  const Eigen::Map<const Eigen::Matrix3Xd> to(target.front().data(), 3, static_cast<Eigen::Index>(target.size()));

  // Eigen::umeyama solves Umeyama (1991), Eqs. (34)-(43), but does not say when the answer is
  // not determined: the cross-covariance of the centred points must have rank 2 or more.
  const Matrix3 covariance = (to.colwise() - to.rowwise().mean()) * (from.colwise() - from.rowwise().mean()).transpose() /
                             static_cast<double>(source.size());
  const Vector3 d = Eigen::JacobiSVD<Matrix3>(covariance).singularValues();
  const int rank = static_cast<int>((d.array() > std::numeric_limits<double>::epsilon()).count());
  if (rank < 2) {
    return Status::error(Status::Code::kDegenerate, "umeyama: the points are coincident or collinear (covariance rank " +
                                                        std::to_string(rank) + "), the alignment is not determined");
  }
  const Eigen::Matrix4d T = Eigen::umeyama(from, to, with_scale);
  SimilarityTransform result;
  result.scale = with_scale ? T.topLeftCorner<3, 3>().col(0).norm() : 1.0;
  result.R_ref_est = T.topLeftCorner<3, 3>() / result.scale;
  result.t_ref_est = T.topRightCorner<3, 1>();
  return result;
}

// ---------------------------------------------------------------------------------------------

ErrorStats compute_error_stats(const std::vector<double>& errors) {
  ErrorStats stats;
  stats.count = errors.size();
  if (errors.empty()) return stats;
  const double n = static_cast<double>(errors.size());
  double sum = 0.0;
  double sse = 0.0;
  stats.min = errors.front();
  stats.max = errors.front();
  for (double e : errors) {
    sum += e;
    sse += e * e;
    stats.min = std::min(stats.min, e);
    stats.max = std::max(stats.max, e);
  }
  stats.mean = sum / n;
  stats.sse = sse;
  stats.rmse = std::sqrt(sse / n);
  double var = 0.0;
  for (double e : errors) var += (e - stats.mean) * (e - stats.mean);
  stats.std = std::sqrt(var / n);
  std::vector<double> sorted = errors;
  const std::size_t mid = sorted.size() / 2;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(mid), sorted.end());
  const double upper = sorted[mid];
  if (sorted.size() % 2 == 1) {
    stats.median = upper;
  } else {
    const double lower = *std::max_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(mid));
    stats.median = (lower + upper) / 2.0;
  }
  return stats;
}

ApeResult compute_ape(const std::vector<Isometry3>& T_world_ref, const std::vector<Isometry3>& T_world_est) {
  ApeResult ape;
  const std::size_t n = std::min(T_world_ref.size(), T_world_est.size());
  ape.translation_m.resize(n);
  ape.rotation_rad.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    ape.translation_m[i] = (T_world_est[i].translation() - T_world_ref[i].translation()).norm();
    // evo's E = P^-1 Q (estimate P, reference Q); the angle is that of its rotation block.
    const Matrix3 R_error = T_world_est[i].linear().transpose() * T_world_ref[i].linear();
    ape.rotation_rad[i] = rotation_angle_of(R_error);
  }
  ape.translation = compute_error_stats(ape.translation_m);
  ape.rotation_deg = compute_error_stats(to_degrees(ape.rotation_rad));
  return ape;
}

// ---------------------------------------------------------------------------------------------

const char* to_string(DeltaUnit unit) {
  switch (unit) {
    case DeltaUnit::kFrames: return "frames";
    case DeltaUnit::kMetres: return "m";
  }
  return "unknown";
}

bool parse_delta_unit(const std::string& text, DeltaUnit* unit) {
  if (text == "m" || text == "metres" || text == "meters")
    *unit = DeltaUnit::kMetres;
  else if (text == "f" || text == "frames")
    *unit = DeltaUnit::kFrames;
  else
    return false;
  return true;
}

Result<std::vector<std::pair<std::size_t, std::size_t>>> rpe_pairs(const std::vector<Isometry3>& T_world_est,
                                                                   const RpeSettings& settings) {
  if (!(settings.delta > 0.0) || !std::isfinite(settings.delta)) {
    return invalid("rpe: delta must be > 0, got " + format_number(settings.delta));
  }
  std::vector<std::size_t> ids;
  if (settings.unit == DeltaUnit::kFrames) {
    if (settings.delta != std::floor(settings.delta)) {
      return invalid("rpe: a delta in frames must be a whole number, got " + format_number(settings.delta));
    }
    const auto step = static_cast<std::size_t>(settings.delta);
    for (std::size_t i = 0; i < T_world_est.size(); i += step) ids.push_back(i);
  } else {
    // The path of the estimate, reset at each chosen index; pose 0 is not itself chosen.
    double path = 0.0;
    for (std::size_t i = 0; i < T_world_est.size(); ++i) {
      if (i > 0) path += (T_world_est[i].translation() - T_world_est[i - 1].translation()).norm();
      if (path >= settings.delta) {
        ids.push_back(i);
        path = 0.0;
      }
    }
  }
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (std::size_t k = 1; k < ids.size(); ++k) pairs.emplace_back(ids[k - 1], ids[k]);
  if (pairs.empty()) {
    return Status::error(Status::Code::kInsufficientData, "rpe: delta " + format_number(settings.delta) + " " +
                                                              to_string(settings.unit) + " gives no pose pair on the estimate (" +
                                                              std::to_string(T_world_est.size()) + " poses)");
  }
  return pairs;
}

Result<RpeResult> compute_rpe(const std::vector<Isometry3>& T_world_ref, const std::vector<Isometry3>& T_world_est,
                              const RpeSettings& settings) {
  if (T_world_ref.size() != T_world_est.size()) {
    return invalid("rpe: " + std::to_string(T_world_ref.size()) + " reference poses but " + std::to_string(T_world_est.size()) +
                   " estimated poses");
  }
  auto pairs = rpe_pairs(T_world_est, settings);
  if (!pairs) return pairs.status();
  RpeResult rpe;
  rpe.pairs = std::move(pairs.value());
  rpe.translation_m.reserve(rpe.pairs.size());
  rpe.rotation_rad.reserve(rpe.pairs.size());
  for (const auto& [i, j] : rpe.pairs) {
    // Isometry inverses transpose the rotation block, as evo's se3_inverse does.
    const Isometry3 T_ref_i_j = T_world_ref[i].inverse() * T_world_ref[j];
    const Isometry3 T_est_i_j = T_world_est[i].inverse() * T_world_est[j];
    const Isometry3 E = T_ref_i_j.inverse() * T_est_i_j;
    rpe.translation_m.push_back(E.translation().norm());
    rpe.rotation_rad.push_back(rotation_angle_of(E.linear()));
  }
  rpe.translation = compute_error_stats(rpe.translation_m);
  rpe.rotation_deg = compute_error_stats(to_degrees(rpe.rotation_rad));
  return rpe;
}

// ---------------------------------------------------------------------------------------------

CorruptionResult count_corruptions(const std::vector<double>& stamps, const std::vector<double>& errors_m,
                                   const CorruptionSettings& settings) {
  CorruptionResult result;
  const std::size_t n = std::min(stamps.size(), errors_m.size());
  if (n == 0) return result;
  result.duration_s = stamps[n - 1] - stamps[0];
  bool corrupted = false;
  bool returning = false;  // corrupted, and back within the threshold since return_s
  double return_s = 0.0;
  CorruptionEpisode episode;
  auto close_episode = [&](double end_s, bool recovered) {
    episode.end_s = end_s;
    episode.recovered = recovered;
    result.episodes.push_back(episode);
    corrupted = false;
    returning = false;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const double t = stamps[i];
    const double error = errors_m[i];
    // A NaN error (cannot happen for finite poses) counts as beyond.
    const bool beyond = !(error <= settings.threshold_m);
    if (corrupted && returning && beyond && t - return_s >= settings.recovery_s) close_episode(return_s, true);
    if (beyond) {
      if (!corrupted) {
        corrupted = true;
        episode = CorruptionEpisode{};
        episode.start_s = t;
        episode.peak_error_m = error;
      }
      returning = false;  // a short dip below the threshold stays part of the episode
      episode.peak_error_m = std::max(episode.peak_error_m, error);
    } else if (corrupted && !returning) {
      returning = true;
      return_s = t;
    }
  }
  if (corrupted) {
    if (returning) {
      close_episode(return_s, true);  // back within for the rest of the data
    } else {
      close_episode(stamps[n - 1], false);
    }
  }
  result.count = result.episodes.size();
  for (const CorruptionEpisode& e : result.episodes) result.time_corrupted_s += e.end_s - e.start_s;
  return result;
}

// ---------------------------------------------------------------------------------------------

Result<EvalReport> evaluate_trajectories(const std::vector<ReferencePose>& ref, const std::vector<ReferencePose>& est,
                                         const EvalSettings& settings) {
  if (Status s = check_trajectory(ref, "reference"); !s) return s;
  if (Status s = check_trajectory(est, "estimate"); !s) return s;
  if (!(settings.corruption.threshold_m > 0.0)) {
    return invalid("the corruption threshold must be > 0 m, got " + format_number(settings.corruption.threshold_m));
  }
  if (!(settings.corruption.recovery_s >= 0.0)) {
    return invalid("the corruption recovery time must be >= 0 s, got " + format_number(settings.corruption.recovery_s));
  }

  EvalReport report;
  report.settings = settings;
  report.ref_poses = ref.size();
  report.est_poses = est.size();
  report.ref_start_s = ref.front().stamp;

  std::vector<double> ref_stamps(ref.size()), est_stamps(est.size());
  for (std::size_t i = 0; i < ref.size(); ++i) ref_stamps[i] = ref[i].stamp;
  for (std::size_t i = 0; i < est.size(); ++i) est_stamps[i] = est[i].stamp;
  auto association = associate(ref_stamps, est_stamps, settings.association);
  if (!association) return association.status();
  report.association = std::move(association.value());

  const std::size_t n = report.association.size();
  report.stamps.resize(n);
  report.T_world_ref.resize(n);
  report.T_world_est.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    report.stamps[k] = ref[report.association.ref_indices[k]].stamp;
    report.T_world_ref[k] = ref[report.association.ref_indices[k]].T_world_imu;
    report.T_world_est[k] = est[report.association.est_indices[k]].T_world_imu;
  }

  if (settings.align != AlignMode::kNone) {
    std::vector<Vector3> source(n), target(n);
    for (std::size_t k = 0; k < n; ++k) {
      source[k] = report.T_world_est[k].translation();
      target[k] = report.T_world_ref[k].translation();
    }
    auto alignment = umeyama_alignment(source, target, settings.align == AlignMode::kSim3);
    if (!alignment) return alignment.status();
    report.alignment = alignment.value();
    for (Isometry3& T : report.T_world_est) T = report.alignment.apply(T);
  }

  report.ape = compute_ape(report.T_world_ref, report.T_world_est);

  if (settings.compute_rpe) {
    auto rpe = compute_rpe(report.T_world_ref, report.T_world_est, settings.rpe);
    if (rpe) {
      report.rpe = std::move(rpe.value());
    } else {
      report.rpe_status = rpe.status();
    }
  } else {
    report.rpe_status = Status::error(Status::Code::kUnsupported, "rpe: not requested");
  }

  report.corruption = count_corruptions(report.stamps, report.ape.translation_m, settings.corruption);
  return report;
}

}  // namespace tether
