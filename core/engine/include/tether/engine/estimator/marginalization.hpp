// Marginalization of states that leave the sliding window, by a Schur complement, into a
// linear prior on the states they were connected to (the paper's "marginalize old frames").
//
// Factors are generic Ceres cost functions over state blocks; each is linearized at the current
// estimate (tangent Jacobians through the pose manifold), the normal equations of all factors
// touching the marginalized blocks are formed, the marginalized part is eliminated, and the
// result is a LinearPriorFactor 0.5 |A (x [-] x_lin) + b|^2 over the remaining blocks.
#pragma once

#include <tether/status.hpp>
#include <tether/types.hpp>

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <memory>
#include <vector>

namespace tether {

/// A pose block (7 doubles, SE(3) manifold of se3_manifold.hpp) or a plain vector block.
enum class BlockKind { kPose, kVector };

/// One parameter block of a factor.
struct BlockRef {
  double* data = nullptr;
  int size = 0;  ///< ambient size (7 for poses)
  BlockKind kind = BlockKind::kVector;
  int tangent_size() const { return kind == BlockKind::kPose ? 6 : size; }
};

/// A factor as the window keeps it: the cost function and the blocks it acts on, in order.
struct FactorRecord {
  std::shared_ptr<ceres::CostFunction> cost;
  std::shared_ptr<ceres::LossFunction> loss;  ///< may be null
  std::vector<BlockRef> blocks;
};

/// 0.5 |A d + b|^2, d = the tangent difference of every block to its linearization point
/// (pose: Log(T_lin^-1 T), vector: x - x_lin), stacked in block order.
class LinearPriorFactor final : public ceres::CostFunction {
 public:
  LinearPriorFactor(std::vector<BlockRef> blocks, Eigen::MatrixXd A, Eigen::VectorXd b);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  const std::vector<BlockRef>& blocks() const { return blocks_; }

 private:
  std::vector<BlockRef> blocks_;            ///< data pointers identify the blocks; sizes and kinds
  std::vector<std::vector<double>> x_lin_;  ///< linearization points, per block
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
};

/// Result of a marginalization: the new prior (null when nothing remains connected).
struct Marginalization {
  std::shared_ptr<LinearPriorFactor> prior;
  std::size_t factors_used = 0;
  int marginalized_dims = 0;
  int kept_dims = 0;
};

/// Eliminates `marginalized` (block data pointers) from `factors` (every factor that touches
/// them; factors that touch none are ignored). Fails only on non-finite linearizations.
Result<Marginalization> marginalize(const std::vector<FactorRecord>& factors, const std::vector<double*>& marginalized,
                                    double eigen_floor = 1e-9);

}  // namespace tether
