// The sliding window as a Ceres problem: its state blocks and factors, solved, and the marginal
// covariance of one pose. The window keeps ownership of every cost, loss and manifold; a problem
// is built for each solve (Ceres problems are cheap next to the registration costs they hold).
// Internal to core/src/estimator (sliding_window.cpp); not installed.
#pragma once

#include <tether/engine/estimator/marginalization.hpp>
#include <tether/factor/se3_manifold.hpp>
#include <tether/types.hpp>

#include <optional>
#include <vector>

namespace tether {

struct WindowProblem {
  std::vector<BlockRef> states;        ///< every state block, in the order Ceres gets them (poses on the SE(3) manifold)
  std::vector<FactorRecord> factors;   ///< every residual, in window order
  Se3Manifold* manifold = nullptr;    ///< the pose blocks' (Ceres takes it mutable)
};

struct WindowSolveSettings {
  int max_iterations = 10;
  double max_solver_time = 1.0;  ///< [s]
  int num_threads = 1;
};

/// Levenberg-Marquardt with sparse normal Cholesky; the blocks are updated in place.
void solve_window(const WindowProblem& problem, const WindowSolveSettings& settings);

/// The marginal covariance of the pose block `pose` in its tangent [omega; v] (rad^2, m^2): what
/// every factor of the window knows of it, at the current linearization. Null when the window's
/// Jacobian is rank deficient.
std::optional<Matrix6> window_pose_covariance(const WindowProblem& problem, double* pose, int num_threads);

}  // namespace tether
