// Marginalization by Schur complement: on a linear problem it must be exact.
#include <tether/engine/estimator/marginalization.hpp>

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <random>

namespace tether {
namespace {

// r = M [x_a; x_b; ...] - z over 2-dimensional blocks.
class LinearFactor final : public ceres::CostFunction {
 public:
  LinearFactor(Eigen::MatrixXd M, Eigen::VectorXd z, int blocks) : M_(std::move(M)), z_(std::move(z)) {
    set_num_residuals(static_cast<int>(z_.size()));
    mutable_parameter_block_sizes()->assign(blocks, 2);
  }
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const int n = static_cast<int>(parameter_block_sizes().size());
    Eigen::VectorXd x(2 * n);
    for (int k = 0; k < n; ++k) x.segment<2>(2 * k) = Eigen::Map<const Eigen::Vector2d>(p[k]);
    Eigen::Map<Eigen::VectorXd>(residuals, z_.size()) = M_ * x - z_;
    if (jacobians) {
      for (int k = 0; k < n; ++k) {
        if (jacobians[k]) {
          Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>(jacobians[k], z_.size(), 2) =
              M_.middleCols(2 * k, 2);
        }
      }
    }
    return true;
  }

 private:
  Eigen::MatrixXd M_;
  Eigen::VectorXd z_;
};

TEST(Marginalization, IsExactOnALinearProblem) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  const auto random = [&](int r, int c) {
    Eigen::MatrixXd m(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) m(i, j) = n(rng);
    return m;
  };
  double x[3][2] = {{0.1, -0.2}, {0.3, 0.0}, {-0.5, 0.4}};
  const auto ref = [&](int k) { return BlockRef{x[k], 2, BlockKind::kVector}; };
  std::vector<FactorRecord> factors = {
      {std::make_shared<LinearFactor>(random(2, 2), random(2, 1), 1), nullptr, {ref(0)}},
      {std::make_shared<LinearFactor>(random(3, 4), random(3, 1), 2), nullptr, {ref(0), ref(1)}},
      {std::make_shared<LinearFactor>(random(3, 4), random(3, 1), 2), nullptr, {ref(0), ref(2)}},
      {std::make_shared<LinearFactor>(random(3, 4), random(3, 1), 2), nullptr, {ref(1), ref(2)}},
  };
  const auto solve = [](const std::vector<FactorRecord>& fs) {
    ceres::Problem::Options o;
    o.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(o);
    for (const FactorRecord& f : fs) {
      std::vector<double*> blocks;
      for (const BlockRef& b : f.blocks) blocks.push_back(b.data);
      problem.AddResidualBlock(f.cost.get(), nullptr, blocks);
    }
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_QR;
    options.function_tolerance = 1e-16;
    options.gradient_tolerance = 1e-16;
    options.parameter_tolerance = 1e-16;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
  };

  double saved[3][2];
  std::copy(&x[0][0], &x[0][0] + 6, &saved[0][0]);
  solve(factors);
  const Eigen::Vector2d full1(x[1][0], x[1][1]), full2(x[2][0], x[2][1]);

  std::copy(&saved[0][0], &saved[0][0] + 6, &x[0][0]);
  auto result = marginalize(factors, {x[0]});
  ASSERT_TRUE(result) << result.status().message();
  ASSERT_TRUE(result->prior);
  EXPECT_EQ(result->factors_used, 3u);
  EXPECT_EQ(result->marginalized_dims, 2);
  EXPECT_EQ(result->kept_dims, 4);
  std::vector<FactorRecord> reduced = {factors[3], {result->prior, nullptr, result->prior->blocks()}};
  solve(reduced);
  EXPECT_LT((Eigen::Vector2d(x[1][0], x[1][1]) - full1).norm(), 1e-7);
  EXPECT_LT((Eigen::Vector2d(x[2][0], x[2][1]) - full2).norm(), 1e-7);
}

TEST(Marginalization, NothingToDoWithoutConnectedFactors) {
  double a[2] = {0, 0};
  auto result = marginalize({}, {a});
  ASSERT_TRUE(result);
  EXPECT_FALSE(result->prior);
}

}  // namespace
}  // namespace tether
