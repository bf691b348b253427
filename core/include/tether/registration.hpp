// RegistrationBackend: the point cloud registration error that every registration factor uses
// (paper Eqs. 2-3). Scan-to-scan factors, scan-to-map factors, the odometry at initialization
// and the refinement of global-localization hypotheses all go through this one contract, so any
// backend (VGICP, NDT, yours) serves all of them.
//
// Core turns the terms returned here into factors (chain rule to both poses); a backend only
// knows one relative pose, T_target_source.
#pragma once

#include <tether/module.hpp>
#include <tether/types.hpp>

#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace tether {

/// Backend-specific model of a point set used as the fixed side of a registration (a voxel map
/// of Gaussians, an NDT grid, a kd-tree). Immutable once built, so it may be shared across
/// threads and factors.
class TargetModel {
 public:
  virtual ~TargetModel() = default;
  /// Number of elements (voxels, cells or points), for logs and sanity checks.
  virtual std::size_t size() const = 0;
};

/// Backend-specific model of the moving side (points with covariances, for instance).
/// Immutable once built.
class SourceModel {
 public:
  virtual ~SourceModel() = default;
  /// Number of source points that take part in evaluate().
  virtual std::size_t size() const = 0;
};

/// A target that grows with every inserted frame and forgets old parts (local map for odometry).
/// Not thread-safe: insert/evict must not run concurrently with evaluate() on the same object.
class IncrementalTarget : public TargetModel {
 public:
  /// Adds `source` posed by `T_target_source` into the target.
  virtual Status insert(const SourceModel& source, const Isometry3& T_target_source) = 0;
  /// Removes what was last touched more than `max_age` insertions ago.
  virtual void evict_older_than(std::uint64_t max_age) = 0;
};

/// The registration error and its local quadratic model at one relative pose.
///
/// Tangent space: a perturbation xi = [omega; v] (rotation first, then translation, radians and
/// metres) acts on the right: T(xi) = T_target_source * Exp(xi). With that,
///   cost(T(xi)) ~= cost + gradient^T xi + 0.5 xi^T hessian xi,
/// where cost is the sum over source points of the error of Eq. 3 (no factor 1/2), gradient is
/// its exact derivative and hessian its Gauss-Newton approximation (symmetric, positive
/// semi-definite).
struct RegistrationTerms {
  double cost = 0.0;                   ///< sum of per-point errors (unitless Mahalanobis)
  Vector6 gradient = Vector6::Zero();  ///< d cost / d xi
  Matrix6 hessian = Matrix6::Zero();   ///< Gauss-Newton approximation of d^2 cost / d xi^2
  std::size_t inliers = 0;             ///< source points that found a correspondence
  std::size_t num_points = 0;          ///< source points evaluated
};

/// Settings for the standalone alignment.
struct AlignSettings {
  int max_iterations = 30;            ///< Levenberg-Marquardt iterations
  double rotation_epsilon = 1e-4;     ///< [rad] stop when the update's rotation is below this...
  double translation_epsilon = 1e-4;  ///< [m] ...and its translation below this
  double initial_lambda = 1e-6;       ///< LM damping at the first iteration
  /// Run the target's coarser levels first (a backend's `coarse_levels`), which widens the basin to
  /// about a metre and several degrees. Off when T_init is already good to a voxel (an IMU
  /// prediction), where they would only cost time.
  bool coarse_to_fine = true;
};

/// Outcome of align().
struct AlignResult {
  Isometry3 T_target_source = Isometry3::Identity();
  RegistrationTerms terms;  ///< at the final pose
  int iterations = 0;
  bool converged = false;  ///< the update fell below the epsilons
};

/// What is wrong with a cloud as a registration input, or ok: empty, a non-finite point, fewer
/// than `min_points`, all points identical or collinear. `what` names the cloud in messages.
Status check_registration_cloud(const std::vector<Eigen::Vector3f>& points, std::size_t min_points, const std::string& what);

/// A registration backend. Parameters come from the pipeline's `registration:` section.
///
/// Threading: every const method may be called concurrently from several threads; a backend
/// parallelizes its own reductions with up to ModuleContext::num_threads threads.
/// Ownership: models are shared_ptrs created by the backend's library; they must not outlive the
/// backend object they came from (core keeps the backend alive for the whole run).
/// Failure: bad input (no points, NaN, too few neighbours, degenerate sets) returns a Status that
/// says what was wrong; it never crashes and never returns a silently wrong model.
class RegistrationBackend : public Module {
 public:
  /// Prepares a scan as the moving side: computes per-point covariances or whatever the error
  /// needs. The points are in the frame that T_target_source maps from.
  virtual Result<std::shared_ptr<const SourceModel>> build_source(const PointCloud& cloud) const = 0;

  /// Builds a fixed target from a cloud in one shot (a prior map, possibly millions of points).
  virtual Result<std::shared_ptr<const TargetModel>> build_target(const PointCloud& cloud) const = 0;

  /// Builds a fixed target from an already built source model (scan-to-scan factors reuse the
  /// frame's covariances), in the source's frame.
  virtual Result<std::shared_ptr<const TargetModel>> build_target(const SourceModel& source) const = 0;

  /// An empty target into which frames are inserted (odometry at initialization).
  virtual Result<std::shared_ptr<IncrementalTarget>> create_incremental_target() const = 0;

  /// The registration error of `source` against `target` at `T_target_source`. Both models must
  /// come from this backend (kInvalidArgument otherwise). A pose with no overlap is not an
  /// error: it returns ok with inliers == 0 and zero terms.
  virtual Status evaluate(const TargetModel& target, const SourceModel& source, const Isometry3& T_target_source,
                          RegistrationTerms& terms) const = 0;

  /// Aligns `source` to `target` from `T_init` by minimizing evaluate()'s cost. The default is
  /// Levenberg-Marquardt on SE(3) over evaluate(); backends may override with a faster one.
  virtual Result<AlignResult> align(const TargetModel& target, const SourceModel& source, const Isometry3& T_init,
                                    const AlignSettings& settings) const;

  /// Serializes a target built by build_target(cloud) for the map cache. Default: kUnsupported.
  virtual Status save_target(const TargetModel& target, std::ostream& out) const;
  /// Reads what save_target wrote. Default: kUnsupported.
  virtual Result<std::shared_ptr<const TargetModel>> load_target(std::istream& in) const;

  /// Changes whenever a parameter that affects build_target(cloud) changes; part of the map
  /// cache key together with the map file's identity.
  virtual std::string target_fingerprint() const = 0;
};

}  // namespace tether
