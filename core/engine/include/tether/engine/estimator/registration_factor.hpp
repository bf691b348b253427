// The point cloud registration factor (paper Eqs. 2-3) as one Ceres residual block.
//
// The backend returns the registration cost c, its gradient g and Gauss-Newton Hessian H in the
// tangent space of T_target_source (registration.hpp). The factor's error is the negative log
// likelihood 0.5 * w * c. Ceres minimizes 0.5 |r|^2, so the factor builds r = A xi + b with
//   A^T A = 0.5 w H,  A^T b = 0.5 w g,  |b|^2 = w c,
// from the eigen-decomposition of H: one row per well-constrained direction, plus one residual
// with zero Jacobian that carries the rest of the cost (DESIGN.md, "Factor graph"). The
// decomposition is of H with rotations scaled to metres of point displacement (the length scale
// L below). Directions whose eigenvalue is below `eigen_floor` times the largest are left out: a
// degenerate scan (a corridor) constrains only what it can, and the IMU keeps the rest.
//
// The floor is not only numerical. Plane-regularized covariances (GICP's (eps, 1, 1)) give every
// point a weak in-plane pull towards its voxel's mean, about eps times its pull along the normal.
// In a corridor that pull is all the scan says about the corridor's axis, and it says "no motion"
// (scan-to-scan) or "the voxel centre" (scan-to-map); kept, it drags the estimate along the axis.
// A floor of a few times eps leaves such directions to the IMU (3e-3 against eps = 1e-3: indoor_easy
// 0.38 -> 0.03 m ATE).
//
// Linearization reuse: the backend is called again only when T_target_source has moved by more
// than the relinearization thresholds since the last call; otherwise the stored linear model is
// evaluated at Log(T_lin^-1 T). Old frames in the window barely move, so their factors are almost
// free after the first evaluation, which keeps a 5 s window cheap (iSAM2 does the same).
//
// Parameter blocks: binary factor (pose_target 7, pose_source 7), T_target_source =
// T_world_target^-1 T_world_source; unary (map) factor (pose_source 7), the target being fixed
// in the world frame. Pose blocks follow factor_plugin.hpp.
//
// Threading: Evaluate may be called concurrently by Ceres; the linearization cache is locked.
#pragma once

#include <tether/registration.hpp>

#include <ceres/cost_function.h>

#include <memory>
#include <mutex>

namespace tether {

/// How a registration factor linearizes.
struct RegistrationFactorSettings {
  double weight = 1.0;                     ///< w: scales the registration cost against the IMU
  double relinearize_rotation = 0.002;     ///< [rad] re-evaluate the backend beyond this rotation change
  double relinearize_translation = 0.005;  ///< [m] ... or this translation change
  double eigen_floor = 3e-3;               ///< directions with eigenvalue < floor * max are left out
};

/// The linear model at one relative pose.
struct RegistrationLinearization {
  Isometry3 T_target_source = Isometry3::Identity();
  RegistrationTerms terms;                                              ///< as the backend returned them
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();  ///< rows for the kept directions, zeros elsewhere
  Vector6 b = Vector6::Zero();
  double b_rest = 0.0;                         ///< the zero-Jacobian residual
  Vector6 eigenvalues = Vector6::Zero();       ///< of S H S (rotations in metres), ascending
  Matrix6 eigenvectors = Matrix6::Identity();  ///< of S H S
  double length_scale = 1.0;                   ///< L [m]: S = diag(1/L, 1/L, 1/L, 1, 1, 1)
  int rank = 0;                                ///< kept directions
};

class RegistrationFactor final : public ceres::CostFunction {
 public:
  /// Binary (scan-to-scan) when `unary` is false, unary (scan-to-map) otherwise. The models must
  /// come from `backend`, which must outlive the factor.
  RegistrationFactor(const RegistrationBackend& backend, std::shared_ptr<const TargetModel> target,
                     std::shared_ptr<const SourceModel> source, bool unary, const RegistrationFactorSettings& settings);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  bool unary() const { return unary_; }
  /// Takes `terms`, evaluated by the backend at `T_target_source` (by align(), say), as the
  /// current linearization, so that the first Evaluate near that pose needs no backend call.
  void seed(const Isometry3& T_target_source, const RegistrationTerms& terms);

  /// Re-evaluates the backend at the pose held by the factor's parameter blocks (in the order of
  /// parameter_block_sizes()) when it has moved beyond the relinearization thresholds since the
  /// last linearization, or when there is none. Returns true when it called the backend.
  bool relinearize(double const* const* parameters);
  /// While frozen, Evaluate never calls the backend once a linearization exists: the solver sees
  /// a fixed quadratic model of the registration cost (relinearize() between solves moves it).
  void set_frozen(bool frozen);
  /// The latest linearization (after at least one Evaluate).
  RegistrationLinearization last_linearization() const;
  /// Number of backend evaluations so far (for the reuse statistics).
  std::size_t backend_evaluations() const;
  /// Backend failures so far (the factor then contributes nothing).
  std::size_t failures() const;

  /// Builds the linear model from backend terms (exposed for tests).
  static RegistrationLinearization linearize(const Isometry3& T_target_source, const RegistrationTerms& terms,
                                             const RegistrationFactorSettings& settings);

 private:
  Isometry3 relative_pose(double const* const* parameters) const;
  Vector6 update_locked(const Isometry3& T_target_source, bool allow_backend) const;

  const RegistrationBackend& backend_;
  std::shared_ptr<const TargetModel> target_;
  std::shared_ptr<const SourceModel> source_;
  bool unary_;
  RegistrationFactorSettings settings_;

  mutable std::mutex mutex_;
  mutable bool has_linearization_ = false;
  bool frozen_ = false;
  mutable RegistrationLinearization linearization_;
  mutable std::size_t evaluations_ = 0;
  mutable std::size_t failures_ = 0;
};

/// The adjoint of T for tangent vectors [omega; v]: Exp(Ad_T xi) = T Exp(xi) T^-1.
Matrix6 se3_adjoint(const Isometry3& T);

}  // namespace tether
