// A numeric check of a cost function's Jacobians, on the pose manifold for pose blocks.
//
// A cost function over the window's states reports d residual / d block in the block's ambient
// coordinates (7 columns for a pose, factor_plugin.hpp). What the solver uses is that Jacobian
// times the manifold's PlusJacobian: for a pose block, d residual / d xi with
// Plus(x, xi) = x * Exp(xi) (se3_manifold.hpp). check_jacobians() compares exactly that product
// with central differences of the residual along the tangent (through Plus), so a Jacobian that
// is right only in the tangent directions passes and one with a wrong column fails.
//
//   double pose[7];
//   tether::pose_to_block(T, pose);
//   const auto report = tether::testing::check_jacobians(*cost, {{pose, tether::StateBlock::kPose}});
//   EXPECT_TRUE(report.ok(1e-6)) << report;
//
// Part of tether::testing (installed).
#pragma once

#include <tether/factor_plugin.hpp>

#include <ceres/cost_function.h>

#include <Eigen/Core>

#include <ostream>
#include <string>
#include <vector>

namespace tether::testing {

/// One parameter block of the cost function: its values and what it is (a pose uses the SE(3)
/// manifold; velocity and bias are plain vectors).
struct CheckedBlock {
  double* values = nullptr;
  StateBlock kind = StateBlock::kPose;
};

struct JacobianBlockReport {
  Eigen::MatrixXd analytic;  ///< residuals x tangent: the reported Jacobian times PlusJacobian
  Eigen::MatrixXd numeric;   ///< central differences along the tangent
  double max_abs_error = 0.0;
  double max_rel_error = 0.0;  ///< |analytic - numeric| / max(1, |numeric|), largest entry
};

struct JacobianReport {
  std::string error;  ///< non-empty when the cost could not be evaluated (then no blocks)
  std::vector<JacobianBlockReport> blocks;
  /// True when evaluated and every entry agrees within `tolerance` (relative, absolute below 1).
  bool ok(double tolerance) const;
};

std::ostream& operator<<(std::ostream& out, const JacobianReport& report);

/// Compares `cost`'s Jacobians at `blocks` (one per parameter block, in order) with central
/// differences of step `step` along each tangent direction.
JacobianReport check_jacobians(const ceres::CostFunction& cost, const std::vector<CheckedBlock>& blocks, double step = 1e-6);

}  // namespace tether::testing
