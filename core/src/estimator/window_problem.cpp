#include "window_problem.hpp"

#include <tether/log.hpp>

#include <ceres/ceres.h>

namespace tether {

namespace {

void fill(const WindowProblem& window, ceres::Problem& problem) {
  for (const BlockRef& b : window.states) {
    problem.AddParameterBlock(b.data, b.size, b.kind == BlockKind::kPose ? window.manifold : nullptr);
  }
  std::vector<double*> blocks;
  for (const FactorRecord& f : window.factors) {
    blocks.clear();
    for (const BlockRef& b : f.blocks) blocks.push_back(b.data);
    problem.AddResidualBlock(f.cost.get(), f.loss.get(), blocks);
  }
}

ceres::Problem::Options problem_options() {
  ceres::Problem::Options options;
  options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return options;
}

}  // namespace

void solve_window(const WindowProblem& window, const WindowSolveSettings& settings) {
  ceres::Problem problem(problem_options());
  fill(window, problem);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  options.max_num_iterations = settings.max_iterations;
  options.max_solver_time_in_seconds = settings.max_solver_time;
  options.num_threads = settings.num_threads;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (summary.termination_type == ceres::FAILURE) spdlog::warn("optimization failed: {}", summary.message);
  spdlog::debug("solve: {} iterations ({} successful), cost {:.6g} -> {:.6g}, {}", summary.iterations.size(),
                summary.num_successful_steps, summary.initial_cost, summary.final_cost, summary.message);
}

std::optional<Matrix6> window_pose_covariance(const WindowProblem& window, double* pose, int num_threads) {
  ceres::Problem problem(problem_options());
  fill(window, problem);
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::SPARSE_QR;
  options.num_threads = num_threads;
  ceres::Covariance covariance(options);
  const std::vector<std::pair<const double*, const double*>> blocks = {{pose, pose}};
  if (!covariance.Compute(blocks, &problem)) return std::nullopt;
  Eigen::Matrix<double, 6, 6, Eigen::RowMajor> C;
  if (!covariance.GetCovarianceBlockInTangentSpace(pose, pose, C.data())) return std::nullopt;
  if (!C.allFinite()) return std::nullopt;
  return Matrix6(0.5 * (C + C.transpose()));
}

}  // namespace tether
