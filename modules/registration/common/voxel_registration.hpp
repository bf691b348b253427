// What the voxel-map registration backends (vgicp, ndt) share: the sum of per-point terms over a
// scan, the voxels a point is scored against, Levenberg-Marquardt on SE(3) and the coarse-to-fine
// schedule, the parameters they check alike and the incremental maps' pruning. Each backend
// brings its own error (a Gaussian per voxel for vgicp, Magnusson's score for ndt).
// Private to those modules: not SDK API.
#pragma once

#include <tether/cache_file.hpp>
#include <tether/config.hpp>
#include <tether/lie.hpp>
#include <tether/registration.hpp>
#include <tether/status.hpp>
#include <tether/voxel_hash.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

namespace tether::registration {

/// Sum of per-correspondence terms; one per chunk of points, merged in chunk order.
struct TermsAccumulator {
  double cost = 0.0;
  Eigen::Matrix<double, 6, 1> gradient = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 6> hessian = Eigen::Matrix<double, 6, 6>::Zero();
  std::size_t inliers = 0;  ///< source points with at least one correspondence

  void merge(const TermsAccumulator& other) {
    cost += other.cost;
    gradient += other.gradient;
    hessian += other.hessian;
    inliers += other.inliers;
  }
};

/// The terms of `n` source points, `score(i, acc)` adding point i's to `acc` (and counting it an
/// inlier). Fixed chunks handed out dynamically, summed in chunk order: the result does not depend
/// on the thread count or on which thread ran what, and a thread that the OS parks (the cores are
/// shared) does not hold up the others.
template <class Score>
RegistrationTerms sum_terms(std::size_t n, int num_threads, Score score) {
  constexpr long kChunk = 1024;
  const long num_points = static_cast<long>(n);
  const long num_chunks = (num_points + kChunk - 1) / kChunk;
  std::vector<TermsAccumulator> partial(static_cast<std::size_t>(num_chunks));
#pragma omp parallel for num_threads(num_threads) schedule(dynamic, 1) if (num_threads > 1 && num_chunks > 1)
  for (long chunk = 0; chunk < num_chunks; ++chunk) {
    TermsAccumulator acc;
    const long end = std::min(num_points, (chunk + 1) * kChunk);
    for (long i = chunk * kChunk; i < end; ++i) score(static_cast<std::size_t>(i), acc);
    partial[static_cast<std::size_t>(chunk)] = acc;
  }
  TermsAccumulator total;
  for (const TermsAccumulator& acc : partial) total.merge(acc);
  RegistrationTerms terms;
  terms.num_points = n;
  terms.inliers = total.inliers;
  if (total.inliers == 0) return terms;
  terms.cost = total.cost;
  terms.gradient = total.gradient;
  terms.hessian = 0.5 * (total.hessian + total.hessian.transpose());  // symmetric, whatever rounding left uneven
  return terms;
}

/// Calls `visit(slot)` for the voxel of `key` (neighbors = 1), it and its 6 face neighbours (7) or
/// its 3x3x3 block (27), where `index` has them; true when a visit returned true.
template <class Visit>
bool visit_neighbors(const VoxelIndex& index, std::uint64_t key, int neighbors, Visit visit) {
  bool found = false;
  if (neighbors == 1) {
    const std::int32_t slot = index.find(key);
    if (slot >= 0) found = visit(slot);
    return found;
  }
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        if (neighbors == 7 && std::abs(dx) + std::abs(dy) + std::abs(dz) > 1) continue;
        std::uint64_t neighbor;
        if (!offset_voxel(key, dx, dy, dz, neighbor)) continue;
        const std::int32_t slot = index.find(neighbor);
        if (slot < 0) continue;
        found |= visit(slot);
      }
    }
  }
  return found;
}

/// The neighbourhood parameter (`key` in `params`): 1, 7 or 27.
inline Status check_neighbors(const Config& params, const std::string& key, int neighbors) {
  if (neighbors == 1 || neighbors == 7 || neighbors == 27) return Status::ok();
  return Status::error(Status::Code::kInvalidArgument, params[key].location().to_string() + ": must be 1, 7 or 27");
}

/// Levenberg-Marquardt on SE(3) over one level, continuing from result.T_target_source:
/// `evaluate(T)` gives the terms at a pose and `acceptance(terms)` the cost a step must not raise.
/// `backend` names the backend in errors; `no_overlap` says what an empty start means.
template <class Evaluate, class Acceptance>
Status levenberg_marquardt(Evaluate evaluate, Acceptance acceptance, const AlignSettings& settings, AlignResult& result,
                           const std::string& backend, const std::string& no_overlap) {
  RegistrationTerms current = evaluate(result.T_target_source);
  if (current.inliers == 0) return Status::error(Status::Code::kInsufficientData, backend + ": " + no_overlap);
  result.terms = current;
  result.converged = false;
  double lambda = settings.initial_lambda;
  int rejections = 0;  // consecutive rejected steps
  for (int iteration = 0; iteration < settings.max_iterations; ++iteration) {
    Matrix6 H = current.hessian;
    H.diagonal().array() += lambda * (1.0 + H.diagonal().array());
    const Vector6 delta = H.ldlt().solve(-current.gradient);
    if (!delta.allFinite()) return Status::error(Status::Code::kDegenerate, backend + ": the registration Hessian is singular");
    // An undamped step below the tolerances would not move the pose: converged where we are.
    if (rejections == 0 && delta.template head<3>().norm() < settings.rotation_epsilon &&
        delta.template tail<3>().norm() < settings.translation_epsilon) {
      result.converged = true;
      break;
    }
    ++result.iterations;
    const Isometry3 candidate_pose = result.T_target_source * se3_exp(delta);
    RegistrationTerms candidate = evaluate(candidate_pose);
    if (candidate.inliers > 0 && acceptance(candidate) <= acceptance(current)) {
      result.T_target_source = candidate_pose;
      current = candidate;
      lambda = std::max(lambda * 0.1, 1e-12);
      rejections = 0;
    } else if (++rejections >= 10 || (delta.template head<3>().norm() < 10.0 * settings.rotation_epsilon &&
                                      delta.template tail<3>().norm() < 10.0 * settings.translation_epsilon)) {
      // No damped step lowers the cost, or a step this small fails only on the error's
      // voxel-boundary jumps: a minimum as far as the quadratic model can tell.
      result.converged = true;
      break;
    } else {
      lambda *= 10.0;
    }
  }
  result.terms = current;
  return Status::ok();
}

/// Aligns level by level, coarse to fine (`levels` in that order), from T_init: `solve(level,
/// level_settings, result)` runs one level. Coarse levels only bring the pose into the basin of
/// the finer one, so they stop at ten times the tolerances.
template <class Level, class Solve>
Result<AlignResult> align_coarse_to_fine(const std::vector<const Level*>& levels, const Isometry3& T_init,
                                         const AlignSettings& settings, Solve solve) {
  AlignResult result;
  result.T_target_source = T_init;
  for (std::size_t l = 0; l < levels.size(); ++l) {
    AlignSettings level_settings = settings;
    if (l + 1 < levels.size()) {
      level_settings.rotation_epsilon *= 10.0;
      level_settings.translation_epsilon *= 10.0;
    }
    if (Status status = solve(*levels[l], level_settings, result); !status) return status;
  }
  return result;
}

/// A level that read_voxel_level read back, as the backend's level type: the stored matrices go to
/// `matrices` (covariances for vgicp, inverse covariances for ndt). False when two voxels share a
/// key (a cache that was not written by save_target).
template <class Level>
bool restore_level(StoredVoxelLevel&& stored, Level& level, std::vector<Eigen::Matrix3d> Level::*matrices) {
  level.resolution = stored.resolution;
  level.inv_resolution = 1.0 / stored.resolution;
  level.keys = std::move(stored.keys);
  level.first = std::move(stored.first);
  level.means = std::move(stored.means);
  level.*matrices = std::move(stored.matrices);
  level.index.rebuild(level.keys);
  return level.index.size() == level.keys.size();
}

/// Keeps the entries i with keep[i] of every column (the same length as `keep`), in order.
template <class... Columns>
std::size_t keep_where(const std::vector<bool>& keep, Columns&... columns) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    if (!keep[i]) continue;
    if (out != i) ((columns[out] = columns[i]), ...);
    ++out;
  }
  (columns.resize(out), ...);
  return out;
}

}  // namespace tether::registration
