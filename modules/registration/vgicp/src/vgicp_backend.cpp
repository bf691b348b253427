// VGICP registration backend (paper Eqs. 2-3, Koide et al. 2021): per-point Gaussians from k
// nearest neighbours, a target voxel map of averaged Gaussians, and the distribution-to-
// distribution error with the fused covariance, reduced over source points in parallel.
#include "covariance.hpp"
#include "d2d_error.hpp"
#include "voxel_map.hpp"

#include <tether/cache_file.hpp>
#include <tether/lie.hpp>
#include <tether/registration.hpp>
#include <tether/settings_table.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <istream>
#include <limits>
#include <mutex>
#include <ostream>
#include <sstream>

namespace tether::vgicp {

/// Parameters of the backend, as read from the pipeline's `registration:` section.
struct Settings {
  double resolution = 1.0;                                 ///< [m] voxel edge of the target map
  int k_neighbors = 10;                                    ///< neighbours per covariance (point itself included)
  Regularization regularization = Regularization::kPlane;  ///< how neighbourhood covariances are conditioned
  double regularization_epsilon = 1e-3;                    ///< smallest eigenvalue after regularization (see above)
  int neighbor_voxels = 1;                                 ///< voxels looked up per source point: 1, 7 or 27
  int coarse_levels = 2;                                   ///< extra coarser target levels used by align()
  double coarse_factor = 2.0;                              ///< resolution ratio between consecutive levels
  int min_points_per_voxel = 1;                            ///< voxels with fewer Gaussians are dropped
  double split_gap = 0.05;                                 ///< [m] parallel surfaces further apart get a Gaussian each; 0: off
  int num_threads = 1;                                     ///< threads for covariances and reductions
};

namespace {

const char* to_string(Regularization method) {
  switch (method) {
    case Regularization::kPlane: return "plane";
    case Regularization::kNormalizedMinEig: return "normalized_min_eig";
    case Regularization::kMinEig: return "min_eig";
  }
  return "?";
}

/// Source: points with their regularized covariances.
class VgicpSource final : public SourceModel {
 public:
  std::size_t size() const override { return means.size(); }
  std::vector<Eigen::Vector3d> means;  ///< [m] source frame
  std::vector<Eigen::Matrix3d> covs;   ///< [m^2] (unit scale with plane regularization)
};

/// One-shot target; levels_[0] is the finest, the others are coarser (for align()).
/// One-shot target: the fine level, and the coarser ones that align() runs first. Targets of
/// maps get them at once (they are built once and cached); a scan's own target (one per frame)
/// builds them on the first align() that asks, which the estimator's alignments from the IMU
/// prediction never do.
class VgicpTarget final : public TargetModel {
 public:
  std::size_t size() const override { return fine.size(); }

  VoxelLevel fine;
  bool split_surfaces = false;  ///< parallel surfaces keep a Gaussian each (targets from clouds)

  /// The coarse levels, finest first, built from the fine level's Gaussians on first use.
  /// Thread-safe: `fine` is never touched, and the coarse levels are built once under a lock.
  const std::vector<VoxelLevel>& coarse_levels(const Settings& settings) const {
    if (!coarse_complete_.load(std::memory_order_acquire)) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!coarse_complete_.load(std::memory_order_relaxed)) {
        coarse_ = build_coarse_levels(settings);
        coarse_complete_.store(true, std::memory_order_release);
      }
    }
    return coarse_;
  }

  /// For a target read back from a cache: its coarse levels as stored.
  void set_coarse_levels(std::vector<VoxelLevel> levels) {
    coarse_ = std::move(levels);
    coarse_complete_.store(true, std::memory_order_release);
  }

 private:
  std::vector<VoxelLevel> build_coarse_levels(const Settings& settings) const {
    std::vector<VoxelLevel> levels;
    double resolution = settings.resolution;
    for (int level = 1; level <= settings.coarse_levels; ++level) {
      resolution *= settings.coarse_factor;
      VoxelAccumulator accumulator;
      accumulator.resolution = resolution;
      accumulator.with_spread = true;  // a coarse voxel is as wide as what it holds: the wider basin
      for (std::size_t g = 0; g < fine.means.size(); ++g) accumulator.add(fine.means[g], fine.covs[g], 0);
      levels.push_back(accumulator.finalize(1));
      if (split_surfaces && settings.split_gap > 0.0) {
        // A coarse level that averaged a wall's faces would hand the fine one a pose nearer the
        // wrong face. Each fine Gaussian stands for a patch, so two of them make a layer.
        SurfaceLayerSettings layers;
        layers.min_gap = settings.split_gap;
        layers.min_samples = 2;
        levels.back() = split_surface_layers(levels.back(), fine.means, fine.covs, layers, true);
      }
    }
    return levels;
  }

  mutable std::mutex mutex_;
  mutable std::atomic<bool> coarse_complete_{false};
  mutable std::vector<VoxelLevel> coarse_;
};

class VgicpIncrementalTarget final : public IncrementalTarget {
 public:
  VgicpIncrementalTarget(double resolution, std::uint32_t min_points) : min_points_(min_points) {
    accumulator_.resolution = resolution;
    level_.resolution = resolution;
    level_.inv_resolution = 1.0 / resolution;
  }

  std::size_t size() const override { return level_.size(); }

  Status insert(const SourceModel& source, const Isometry3& T_target_source) override {
    const auto* frame = dynamic_cast<const VgicpSource*>(&source);
    if (frame == nullptr) return Status::error(Status::Code::kInvalidArgument, "vgicp: the source model is not a vgicp source");
    if (!T_target_source.matrix().allFinite()) {
      return Status::error(Status::Code::kInvalidArgument, "vgicp: T_target_source is not finite");
    }
    ++stamp_;
    const Eigen::Matrix3d R = T_target_source.linear();
    for (std::size_t i = 0; i < frame->means.size(); ++i) {
      accumulator_.add(T_target_source * frame->means[i], R * frame->covs[i] * R.transpose(), stamp_);
    }
    level_ = accumulator_.finalize(min_points_);
    return Status::ok();
  }

  void evict_older_than(std::uint64_t max_age) override {
    if (stamp_ <= max_age) return;
    accumulator_.drop_before(stamp_ - max_age);
    level_ = accumulator_.finalize(min_points_);
  }

  const VoxelLevel& level() const { return level_; }

 private:
  std::uint32_t min_points_;
  std::uint64_t stamp_ = 0;
  VoxelAccumulator accumulator_;
  VoxelLevel level_;
};

/// Adds the error of one source Gaussian against voxel slot `v`: against its only Gaussian, or,
/// where the voxel holds several surfaces, against the one it fits best (least error).
inline bool accumulate_voxel(const VoxelLevel& level, std::int32_t v, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                             const Eigen::Vector3d& mu_s, const Eigen::Matrix3d& C_s, TermsAccumulator& acc) {
  const std::uint32_t begin = level.first[static_cast<std::size_t>(v)];
  const std::uint32_t end = level.first[static_cast<std::size_t>(v) + 1];
  std::uint32_t best = begin;
  if (end - begin > 1) {
    // The surface the point is nearest to by the target's own shape (the fused covariance
    // would cost an inverse per candidate and chooses the same surface: they are far apart).
    const Eigen::Vector3d p = R * mu_s + t;
    double best_distance = std::numeric_limits<double>::infinity();
    for (std::uint32_t g = begin; g < end; ++g) {
      const Eigen::Vector3d d = p - level.means[g];
      const double distance = d.dot(level.selectors[g] * d);
      if (distance < best_distance) {
        best_distance = distance;
        best = g;
      }
    }
  }
  return accumulate_d2d<true>(R, t, mu_s, C_s, level.means[best], level.covs[best], acc);
}

/// The finest level of a target from this backend, or null.
const VoxelLevel* finest_level(const TargetModel& target) {
  if (const auto* one_shot = dynamic_cast<const VgicpTarget*>(&target)) return &one_shot->fine;
  if (const auto* incremental = dynamic_cast<const VgicpIncrementalTarget*>(&target)) return &incremental->level();
  return nullptr;
}

// Binary target format: magic, format version, fingerprint, levels.
constexpr char kMagic[8] = {'T', 'V', 'G', 'I', 'C', 'P', 'T', '2'};

}  // namespace

class VgicpBackend final : public RegistrationBackend {
 public:
  static const SettingsTable<Settings>& settings_table() {
    using S = Settings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("resolution", "m", "voxel edge of the target map", &S::resolution).range(0.01, 100.0);
      t.add("k_neighbors", "", "neighbours used for each point's covariance (the point included)", &S::k_neighbors).range(3, 64);
      t.add_enum("regularization",
                 std::vector<std::pair<std::string, Regularization>>{{"plane", Regularization::kPlane},
                                                                     {"normalized_min_eig", Regularization::kNormalizedMinEig},
                                                                     {"min_eig", Regularization::kMinEig}},
                 "covariance conditioning: plane = eigenvalues (eps, 1, 1) as in GICP", &S::regularization);
      t.add("regularization_epsilon", "", "smallest eigenvalue after regularization (m^2 for min_eig, relative otherwise)",
            &S::regularization_epsilon)
          .range(1e-6, 1.0);
      t.add("neighbor_voxels", "", "voxels looked up per source point: 1, 7 or 27", &S::neighbor_voxels).range(1, 27);
      t.add("coarse_levels", "",
            "coarser target levels that align() runs first (coarse to fine) unless told the start is a prediction; "
            "0: a basin of about a voxel",
            &S::coarse_levels)
          .range(0, 4);
      t.add("coarse_factor", "", "resolution ratio between consecutive levels", &S::coarse_factor).range(1.5, 8.0);
      t.add("min_points_per_voxel", "", "voxels with fewer points are dropped", &S::min_points_per_voxel).range(1, 1000);
      t.add("split_gap", "m",
            "parallel surfaces in one voxel further apart than this (both faces of a thin wall) keep a Gaussian each; "
            "0 averages them",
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
      if (Status n = registration::check_neighbors(params, "neighbor_voxels", s.neighbor_voxels); !n) return n;
      settings_ = s;
      return Status::ok();
    } catch (const std::exception& e) {
      return Status::error(Status::Code::kInvalidArgument, e.what());
    }
  }

  Result<std::shared_ptr<const SourceModel>> build_source(const PointCloud& cloud) const override {
    auto source = make_source(cloud, "vgicp: source");
    if (!source) return source.status();
    return std::shared_ptr<const SourceModel>(std::move(source.value()));
  }

  Result<std::shared_ptr<const TargetModel>> build_target(const PointCloud& cloud) const override {
    auto source = make_source(cloud, "vgicp: target");
    if (!source) return source.status();
    return build(*source.value(), true);
  }

  // A scan's own model (scan-to-scan targets, one per frame) sees each wall from one side, so only
  // targets from clouds (maps, built once and cached) pay for keeping parallel surfaces apart.
  Result<std::shared_ptr<const TargetModel>> build_target(const SourceModel& source) const override {
    return build(source, false);
  }

  Result<std::shared_ptr<const TargetModel>> build(const SourceModel& source, bool split_surfaces) const {
    const auto* frame = dynamic_cast<const VgicpSource*>(&source);
    if (frame == nullptr) return Status::error(Status::Code::kInvalidArgument, "vgicp: the source model is not a vgicp source");
    if (frame->means.empty()) return Status::error(Status::Code::kInsufficientData, "vgicp: the source model is empty");
    auto target = std::make_shared<VgicpTarget>();
    target->split_surfaces = split_surfaces && settings_.split_gap > 0.0;
    VoxelAccumulator accumulator;
    accumulator.resolution = settings_.resolution;
    for (std::size_t i = 0; i < frame->means.size(); ++i) accumulator.add(frame->means[i], frame->covs[i], 0);
    target->fine = accumulator.finalize(static_cast<std::uint32_t>(settings_.min_points_per_voxel));
    if (target->fine.size() == 0) {
      return Status::error(Status::Code::kInsufficientData, "vgicp: no voxel has min_points_per_voxel = " +
                                                                std::to_string(settings_.min_points_per_voxel) + " points");
    }
    if (target->split_surfaces) {
      SurfaceLayerSettings layers;
      layers.min_gap = settings_.split_gap;
      target->fine = split_surface_layers(target->fine, frame->means, frame->covs, layers, false);
    }
    // A map's coarse levels now, while it is built once; a scan's when an alignment needs them.
    if (split_surfaces) target->coarse_levels(settings_);
    return std::shared_ptr<const TargetModel>(std::move(target));
  }

  Result<std::shared_ptr<IncrementalTarget>> create_incremental_target() const override {
    return std::shared_ptr<IncrementalTarget>(std::make_shared<VgicpIncrementalTarget>(
        settings_.resolution, static_cast<std::uint32_t>(settings_.min_points_per_voxel)));
  }

  Status evaluate(const TargetModel& target, const SourceModel& source, const Isometry3& T_target_source,
                  RegistrationTerms& terms) const override {
    const VoxelLevel* level = finest_level(target);
    const auto* frame = dynamic_cast<const VgicpSource*>(&source);
    if (level == nullptr || frame == nullptr) {
      return Status::error(Status::Code::kInvalidArgument, "vgicp: evaluate() needs a target and a source built by vgicp");
    }
    if (!T_target_source.matrix().allFinite()) {
      return Status::error(Status::Code::kInvalidArgument, "vgicp: T_target_source is not finite");
    }
    terms = evaluate_level(*level, *frame, T_target_source);
    return Status::ok();
  }

  Result<AlignResult> align(const TargetModel& target, const SourceModel& source, const Isometry3& T_init,
                            const AlignSettings& settings) const override {
    const auto* frame = dynamic_cast<const VgicpSource*>(&source);
    std::vector<const VoxelLevel*> levels;  // coarse to fine
    if (const auto* one_shot = dynamic_cast<const VgicpTarget*>(&target)) {
      if (settings.coarse_to_fine) {
        const std::vector<VoxelLevel>& coarse = one_shot->coarse_levels(settings_);
        for (auto it = coarse.rbegin(); it != coarse.rend(); ++it) levels.push_back(&*it);
      }
      levels.push_back(&one_shot->fine);
    } else if (const auto* incremental = dynamic_cast<const VgicpIncrementalTarget*>(&target)) {
      levels.push_back(&incremental->level());
    }
    if (levels.empty() || frame == nullptr) {
      return Status::error(Status::Code::kInvalidArgument, "vgicp: align() needs a target and a source built by vgicp");
    }
    if (!T_init.matrix().allFinite()) return Status::error(Status::Code::kInvalidArgument, "vgicp: T_init is not finite");

    return registration::align_coarse_to_fine(
        levels, T_init, settings, [&](const VoxelLevel& level, const AlignSettings& level_settings, AlignResult& result) {
          return levenberg_marquardt(level, *frame, level_settings, result);
        });
  }

  Status save_target(const TargetModel& target, std::ostream& out) const override {
    const auto* one_shot = dynamic_cast<const VgicpTarget*>(&target);
    if (one_shot == nullptr) {
      return Status::error(Status::Code::kInvalidArgument, "vgicp: save_target() takes a target from build_target()");
    }
    write_model_header(out, kMagic, target_fingerprint());
    std::vector<const VoxelLevel*> levels{&one_shot->fine};
    for (const VoxelLevel& level : one_shot->coarse_levels(settings_)) levels.push_back(&level);
    write_pod(out, static_cast<std::uint64_t>(levels.size()));
    for (const VoxelLevel* level : levels)
      write_voxel_level(out, level->resolution, level->keys, level->first, level->means, level->covs);
    if (!out) return Status::error(Status::Code::kIoError, "vgicp: writing the target failed");
    return Status::ok();
  }

  Result<std::shared_ptr<const TargetModel>> load_target(std::istream& in) const override {
    if (Status header = read_model_header(in, kMagic, target_fingerprint(), "vgicp"); !header) return header;
    std::uint64_t num_levels = 0;
    if (!read_pod(in, num_levels) || num_levels != static_cast<std::uint64_t>(settings_.coarse_levels) + 1) {
      return Status::error(Status::Code::kParseError, "vgicp: bad level count in the target");
    }
    auto target = std::make_shared<VgicpTarget>();
    target->split_surfaces = settings_.split_gap > 0.0;  // saved targets are maps
    std::vector<VoxelLevel> coarse;
    for (std::uint64_t l = 0; l < num_levels; ++l) {
      StoredVoxelLevel stored;
      if (Status read = read_voxel_level(in, stored, "vgicp"); !read) return read;
      VoxelLevel level;
      if (!registration::restore_level(std::move(stored), level, &VoxelLevel::covs))
        return Status::error(Status::Code::kParseError, "vgicp: duplicate voxels in the target");
      level.prepare_selectors();
      if (l == 0) {
        target->fine = std::move(level);
      } else {
        coarse.push_back(std::move(level));
      }
    }
    target->set_coarse_levels(std::move(coarse));
    return std::shared_ptr<const TargetModel>(std::move(target));
  }

  std::string target_fingerprint() const override {
    std::ostringstream out;
    out.precision(17);
    out << "vgicp/2 resolution=" << settings_.resolution << " k=" << settings_.k_neighbors
        << " regularization=" << to_string(settings_.regularization) << " epsilon=" << settings_.regularization_epsilon
        << " coarse_levels=" << settings_.coarse_levels << " coarse_factor=" << settings_.coarse_factor
        << " min_points=" << settings_.min_points_per_voxel << " split_gap=" << settings_.split_gap;
    return out.str();
  }

 private:
  Result<std::shared_ptr<VgicpSource>> make_source(const PointCloud& cloud, const std::string& what) const {
    Status status = check_registration_cloud(cloud.points, static_cast<std::size_t>(settings_.k_neighbors), what);
    if (!status) return status;
    auto source = std::make_shared<VgicpSource>();
    source->covs = estimate_covariances(cloud.points, settings_.k_neighbors, settings_.regularization,
                                        settings_.regularization_epsilon, settings_.num_threads);
    source->means.resize(cloud.points.size());
    for (std::size_t i = 0; i < cloud.points.size(); ++i) source->means[i] = cloud.points[i].cast<double>();
    return source;
  }

  /// Cost, gradient, Hessian and inliers of `frame` against `level` (Eq. 2: sum over points).
  RegistrationTerms evaluate_level(const VoxelLevel& level, const VgicpSource& frame, const Isometry3& T) const {
    const Eigen::Matrix3d R = T.linear();
    const Eigen::Vector3d t = T.translation();
    const int neighbors = settings_.neighbor_voxels;
    return registration::sum_terms(frame.size(), settings_.num_threads, [&](std::size_t i, TermsAccumulator& acc) {
      const Eigen::Vector3d p = R * frame.means[i] + t;
      std::uint64_t key;
      if (!voxel_key(p, level.inv_resolution, key)) return;
      const bool found = registration::visit_neighbors(level.index, key, neighbors, [&](std::int32_t slot) {
        return accumulate_voxel(level, slot, R, t, frame.means[i], frame.covs[i], acc);
      });
      if (found) ++acc.inliers;
    });
  }

  /// Levenberg-Marquardt on SE(3) over one level, continuing from result.T_target_source.
  Status levenberg_marquardt(const VoxelLevel& level, const VgicpSource& frame, const AlignSettings& settings,
                             AlignResult& result) const {
    return registration::levenberg_marquardt([&](const Isometry3& T) { return evaluate_level(level, frame, T); },
                                             [](const RegistrationTerms& terms) { return terms.cost; }, settings, result, "vgicp",
                                             "no correspondences between source and target at the initial pose");
  }

  Settings settings_;
};

}  // namespace tether::vgicp

TETHER_MODULE(tether::RegistrationBackend, tether::vgicp::VgicpBackend, "vgicp", "1.0.0",
              "voxelized GICP: distribution-to-distribution registration against a Gaussian voxel map")
