// NDT registration backend (Biber and Strasser 2003; Magnusson 2009) with the same contract as
// VGICP: source points are scored against the normal distributions of a target grid, and the
// score is turned into a non-negative cost with an exact gradient and a PSD Gauss-Newton Hessian.
#include "ndt_error.hpp"
#include "ndt_grid.hpp"

#include <tether/cache_file.hpp>
#include <tether/lie.hpp>
#include <tether/registration.hpp>
#include <tether/settings_table.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>

namespace tether::ndt {

/// Parameters of the backend, as read from the pipeline's `registration:` section.
struct Settings {
  double resolution = 1.0;          ///< [m] cell edge of the target grid
  double outlier_ratio = 0.55;      ///< expected fraction of source points without a matching cell
  int min_points_per_cell = 6;      ///< cells with fewer points get no distribution
  double eigenvalue_ratio = 0.001;  ///< cell covariance eigenvalues are raised to this times the largest
  int neighbor_cells = 1;           ///< cells scored per source point: 1, 7 or 27
  int coarse_levels = 0;            ///< extra coarser grids that align() runs first (coarse to fine)
  double coarse_factor = 2.0;       ///< resolution ratio between consecutive levels
  double split_gap = 0.05;          ///< [m] parallel surfaces further apart get a distribution each; 0: off
  int num_threads = 1;              ///< threads for the reductions
};

namespace {

class NdtSource final : public SourceModel {
 public:
  std::size_t size() const override { return points.size(); }
  std::vector<Eigen::Vector3d> points;  ///< [m] source frame
};

/// One-shot target; levels[0] is the finest.
class NdtTarget final : public TargetModel {
 public:
  std::size_t size() const override { return levels.empty() ? 0 : levels.front().size(); }
  std::vector<NdtLevel> levels;
};

class NdtIncrementalTarget final : public IncrementalTarget {
 public:
  NdtIncrementalTarget(double resolution, std::uint32_t min_points, double eigenvalue_ratio)
      : min_points_(min_points), eigenvalue_ratio_(eigenvalue_ratio) {
    accumulator_.resolution = resolution;
    level_.resolution = resolution;
    level_.inv_resolution = 1.0 / resolution;
  }

  std::size_t size() const override { return level_.size(); }

  Status insert(const SourceModel& source, const Isometry3& T_target_source) override {
    const auto* frame = dynamic_cast<const NdtSource*>(&source);
    if (frame == nullptr) return Status::error(Status::Code::kInvalidArgument, "ndt: the source model is not an ndt source");
    if (!T_target_source.matrix().allFinite()) {
      return Status::error(Status::Code::kInvalidArgument, "ndt: T_target_source is not finite");
    }
    ++stamp_;
    for (const Eigen::Vector3d& x : frame->points) accumulator_.add(T_target_source * x, stamp_);
    level_ = accumulator_.finalize(min_points_, eigenvalue_ratio_);
    return Status::ok();
  }

  void evict_older_than(std::uint64_t max_age) override {
    if (stamp_ <= max_age) return;
    accumulator_.drop_before(stamp_ - max_age);
    level_ = accumulator_.finalize(min_points_, eigenvalue_ratio_);
  }

  const NdtLevel& level() const { return level_; }

 private:
  std::uint32_t min_points_;
  double eigenvalue_ratio_;
  std::uint64_t stamp_ = 0;
  CellAccumulator accumulator_;
  NdtLevel level_;
};

/// Levels of a target from this backend, coarse to fine; empty if it is not one.
std::vector<const NdtLevel*> levels_of(const TargetModel& target) {
  std::vector<const NdtLevel*> levels;
  if (const auto* one_shot = dynamic_cast<const NdtTarget*>(&target)) {
    for (auto it = one_shot->levels.rbegin(); it != one_shot->levels.rend(); ++it) levels.push_back(&*it);
  } else if (const auto* incremental = dynamic_cast<const NdtIncrementalTarget*>(&target)) {
    levels.push_back(&incremental->level());
  }
  return levels;
}

constexpr char kMagic[8] = {'T', 'N', 'D', 'T', 'G', 'R', 'D', '2'};

/// Scores source point x against cell slot `c`: its only distribution, or, where the cell holds
/// several surfaces, the one the point is nearest to (least Mahalanobis distance).
inline void accumulate_cell(const NdtLevel& level, std::int32_t c, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                            const Eigen::Vector3d& x, const Eigen::Vector3d& p, const ScoreConstants& k, TermsAccumulator& acc) {
  const std::uint32_t begin = level.first[static_cast<std::size_t>(c)];
  const std::uint32_t end = level.first[static_cast<std::size_t>(c) + 1];
  std::uint32_t best = begin;
  if (end - begin > 1) {
    double best_distance = std::numeric_limits<double>::infinity();
    for (std::uint32_t g = begin; g < end; ++g) {
      const Eigen::Vector3d q = p - level.means[g];
      const double distance = q.dot(level.inv_covs[g] * q);
      if (distance < best_distance) {
        best_distance = distance;
        best = g;
      }
    }
  }
  accumulate_p2d(R, t, x, level.means[best], level.inv_covs[best], k, acc);
}

}  // namespace

class NdtBackend final : public RegistrationBackend {
 public:
  static const SettingsTable<Settings>& settings_table() {
    using S = Settings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("resolution", "m", "cell edge of the target grid", &S::resolution).range(0.05, 100.0);
      t.add("outlier_ratio", "", "expected fraction of source points without a matching cell", &S::outlier_ratio)
          .range(0.0, 0.99);
      t.add("min_points_per_cell", "", "cells with fewer points get no distribution", &S::min_points_per_cell).range(3, 10000);
      t.add("eigenvalue_ratio", "", "cell covariance eigenvalues are raised to this fraction of the largest",
            &S::eigenvalue_ratio)
          .range(1e-5, 1.0);
      t.add("neighbor_cells", "", "cells scored per source point: 1, 7 or 27", &S::neighbor_cells).range(1, 27);
      t.add("coarse_levels", "", "coarser grids that align() runs first (coarse to fine)", &S::coarse_levels).range(0, 4);
      t.add("coarse_factor", "", "resolution ratio between consecutive levels", &S::coarse_factor).range(1.5, 8.0);
      t.add("split_gap", "m",
            "parallel surfaces in one cell further apart than this (both faces of a thin wall) keep a distribution "
            "each; 0 merges them",
            &S::split_gap)
          .range(0.0, 10.0);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    try {
      Settings s;
      if (Status read = settings_table().read(params, s); !read) return read;
      s.num_threads = std::max(1, context.num_threads);
      if (Status n = registration::check_neighbors(params, "neighbor_cells", s.neighbor_cells); !n) return n;
      settings_ = s;
      return Status::ok();
    } catch (const std::exception& e) {
      return Status::error(Status::Code::kInvalidArgument, e.what());
    }
  }

  Result<std::shared_ptr<const SourceModel>> build_source(const PointCloud& cloud) const override {
    Status status = check_registration_cloud(cloud.points, 3, "ndt: source");
    if (!status) return status;
    auto source = std::make_shared<NdtSource>();
    source->points.resize(cloud.points.size());
    for (std::size_t i = 0; i < cloud.points.size(); ++i) source->points[i] = cloud.points[i].cast<double>();
    return std::shared_ptr<const SourceModel>(std::move(source));
  }

  Result<std::shared_ptr<const TargetModel>> build_target(const PointCloud& cloud) const override {
    Status status =
        check_registration_cloud(cloud.points, static_cast<std::size_t>(settings_.min_points_per_cell), "ndt: target");
    if (!status) return status;
    NdtSource points;
    points.points.resize(cloud.points.size());
    for (std::size_t i = 0; i < cloud.points.size(); ++i) points.points[i] = cloud.points[i].cast<double>();
    return build(points, true);
  }

  // A scan's own model (scan-to-scan targets, one per frame) sees each wall from one side, so only
  // targets from clouds (maps, built once and cached) pay for keeping parallel surfaces apart.
  Result<std::shared_ptr<const TargetModel>> build_target(const SourceModel& source) const override {
    return build(source, false);
  }

  Result<std::shared_ptr<const TargetModel>> build(const SourceModel& source, bool split_surfaces) const {
    const auto* frame = dynamic_cast<const NdtSource*>(&source);
    if (frame == nullptr) return Status::error(Status::Code::kInvalidArgument, "ndt: the source model is not an ndt source");
    auto target = std::make_shared<NdtTarget>();
    double resolution = settings_.resolution;
    for (int level = 0; level <= settings_.coarse_levels; ++level) {
      CellAccumulator accumulator;
      accumulator.resolution = resolution;
      for (const Eigen::Vector3d& x : frame->points) accumulator.add(x, 0);
      target->levels.push_back(
          accumulator.finalize(static_cast<std::uint32_t>(settings_.min_points_per_cell), settings_.eigenvalue_ratio));
      if (split_surfaces && settings_.split_gap > 0.0) {
        // Every grid keeps parallel surfaces apart: a coarse grid that averaged a wall's faces
        // would hand the fine one a pose nearer the wrong face.
        SurfaceLayerSettings layers;
        layers.min_gap = settings_.split_gap;
        layers.min_samples = static_cast<std::size_t>(settings_.min_points_per_cell);
        target->levels.back() = split_surface_layers(target->levels.back(), frame->points, settings_.eigenvalue_ratio, layers);
      }
      if (target->levels.back().size() == 0) {
        return Status::error(Status::Code::kInsufficientData,
                             "ndt: no cell of " + std::to_string(resolution) + " m has min_points_per_cell = " +
                                 std::to_string(settings_.min_points_per_cell) + " points with a usable spread");
      }
      resolution *= settings_.coarse_factor;
    }
    return std::shared_ptr<const TargetModel>(std::move(target));
  }

  Result<std::shared_ptr<IncrementalTarget>> create_incremental_target() const override {
    return std::shared_ptr<IncrementalTarget>(std::make_shared<NdtIncrementalTarget>(
        settings_.resolution, static_cast<std::uint32_t>(settings_.min_points_per_cell), settings_.eigenvalue_ratio));
  }

  Status evaluate(const TargetModel& target, const SourceModel& source, const Isometry3& T_target_source,
                  RegistrationTerms& terms) const override {
    const std::vector<const NdtLevel*> levels = levels_of(target);
    const auto* frame = dynamic_cast<const NdtSource*>(&source);
    if (levels.empty() || frame == nullptr) {
      return Status::error(Status::Code::kInvalidArgument, "ndt: evaluate() needs a target and a source built by ndt");
    }
    if (!T_target_source.matrix().allFinite())
      return Status::error(Status::Code::kInvalidArgument, "ndt: T_target_source is not finite");
    terms = evaluate_level(*levels.back(), *frame, T_target_source);
    return Status::ok();
  }

  Result<AlignResult> align(const TargetModel& target, const SourceModel& source, const Isometry3& T_init,
                            const AlignSettings& settings) const override {
    std::vector<const NdtLevel*> levels = levels_of(target);
    const auto* frame = dynamic_cast<const NdtSource*>(&source);
    if (levels.empty() || frame == nullptr) {
      return Status::error(Status::Code::kInvalidArgument, "ndt: align() needs a target and a source built by ndt");
    }
    if (!settings.coarse_to_fine) levels.erase(levels.begin(), levels.end() - 1);
    if (!T_init.matrix().allFinite()) return Status::error(Status::Code::kInvalidArgument, "ndt: T_init is not finite");
    return registration::align_coarse_to_fine(
        levels, T_init, settings, [&](const NdtLevel& level, const AlignSettings& level_settings, AlignResult& result) {
          return levenberg_marquardt(level, *frame, level_settings, result);
        });
  }

  Status save_target(const TargetModel& target, std::ostream& out) const override {
    const auto* one_shot = dynamic_cast<const NdtTarget*>(&target);
    if (one_shot == nullptr)
      return Status::error(Status::Code::kInvalidArgument, "ndt: save_target() takes a target from build_target()");
    write_model_header(out, kMagic, target_fingerprint());
    write_pod(out, static_cast<std::uint64_t>(one_shot->levels.size()));
    for (const NdtLevel& level : one_shot->levels)
      write_voxel_level(out, level.resolution, level.keys, level.first, level.means, level.inv_covs);
    if (!out) return Status::error(Status::Code::kIoError, "ndt: writing the target failed");
    return Status::ok();
  }

  Result<std::shared_ptr<const TargetModel>> load_target(std::istream& in) const override {
    if (Status header = read_model_header(in, kMagic, target_fingerprint(), "ndt"); !header) return header;
    std::uint64_t num_levels = 0;
    if (!read_pod(in, num_levels) || num_levels != static_cast<std::uint64_t>(settings_.coarse_levels) + 1) {
      return Status::error(Status::Code::kParseError, "ndt: bad level count in the target");
    }
    auto target = std::make_shared<NdtTarget>();
    for (std::uint64_t l = 0; l < num_levels; ++l) {
      StoredVoxelLevel stored;
      if (Status read = read_voxel_level(in, stored, "ndt"); !read) return read;
      NdtLevel level;
      if (!registration::restore_level(std::move(stored), level, &NdtLevel::inv_covs))
        return Status::error(Status::Code::kParseError, "ndt: duplicate cells in the target");
      target->levels.push_back(std::move(level));
    }
    return std::shared_ptr<const TargetModel>(std::move(target));
  }

  std::string target_fingerprint() const override {
    std::ostringstream out;
    out.precision(17);
    out << "ndt/2 resolution=" << settings_.resolution << " min_points=" << settings_.min_points_per_cell
        << " eigenvalue_ratio=" << settings_.eigenvalue_ratio << " coarse_levels=" << settings_.coarse_levels
        << " coarse_factor=" << settings_.coarse_factor << " split_gap=" << settings_.split_gap;
    return out.str();
  }

 private:
  /// Cost, gradient, Hessian and inliers of `frame` against one grid (sum over points).
  RegistrationTerms evaluate_level(const NdtLevel& level, const NdtSource& frame, const Isometry3& T) const {
    const Eigen::Matrix3d R = T.linear();
    const Eigen::Vector3d t = T.translation();
    const ScoreConstants k = score_constants(level.resolution, settings_.outlier_ratio);
    const int neighbors = settings_.neighbor_cells;
    return registration::sum_terms(frame.size(), settings_.num_threads, [&](std::size_t i, TermsAccumulator& acc) {
      const Eigen::Vector3d& x = frame.points[i];
      const Eigen::Vector3d p = R * x + t;
      std::uint64_t key;
      if (!voxel_key(p, level.inv_resolution, key)) return;
      const bool found = registration::visit_neighbors(level.index, key, neighbors, [&](std::int32_t slot) {
        accumulate_cell(level, slot, R, t, x, p, k, acc);
        return true;
      });
      if (found) ++acc.inliers;
    });
  }

  /// Levenberg-Marquardt on SE(3) over one grid, continuing from result.T_target_source.
  Status levenberg_marquardt(const NdtLevel& level, const NdtSource& frame, const AlignSettings& settings,
                             AlignResult& result) const {
    // Step acceptance counts a point without a cell as a full outlier (the score's value at
    // infinity), so that a step cannot look good by pushing points out of the grid.
    const double outlier_cost = -score_constants(level.resolution, settings_.outlier_ratio).d1;
    return registration::levenberg_marquardt(
        [&](const Isometry3& T) { return evaluate_level(level, frame, T); },
        [&](const RegistrationTerms& terms) {
          return terms.cost + outlier_cost * static_cast<double>(terms.num_points - terms.inliers);
        },
        settings, result, "ndt", "no source point falls into a target cell at the initial pose");
  }

  Settings settings_;
};

}  // namespace tether::ndt

TETHER_MODULE(tether::RegistrationBackend, tether::ndt::NdtBackend, "ndt", "1.0.0",
              "normal distributions transform: point-to-distribution registration against a grid of Gaussians")
