#include <tether/factor/se3_manifold.hpp>
#include <tether/testing/jacobian_check.hpp>

#include <algorithm>
#include <cmath>

namespace tether::testing {

namespace {

int tangent_size(const CheckedBlock& b, int ambient) { return b.kind == StateBlock::kPose ? 6 : ambient; }

// x moved by `delta` along its tangent into `out`.
void plus(const CheckedBlock& b, int ambient, const double* delta, double* out) {
  if (b.kind == StateBlock::kPose) {
    Se3Manifold().Plus(b.values, delta, out);
    return;
  }
  for (int k = 0; k < ambient; ++k) out[k] = b.values[k] + delta[k];
}

}  // namespace

bool JacobianReport::ok(double tolerance) const {
  if (!error.empty()) return false;
  return std::all_of(blocks.begin(), blocks.end(), [&](const JacobianBlockReport& b) { return b.max_rel_error <= tolerance; });
}

std::ostream& operator<<(std::ostream& out, const JacobianReport& report) {
  if (!report.error.empty()) return out << "jacobian check: " << report.error;
  for (std::size_t i = 0; i < report.blocks.size(); ++i) {
    const JacobianBlockReport& b = report.blocks[i];
    out << "block " << i << ": max abs error " << b.max_abs_error << ", max rel error " << b.max_rel_error << "\n";
    if (b.max_rel_error > 1e-6) {
      out << "  analytic (residual x tangent):\n" << b.analytic << "\n  numeric:\n" << b.numeric << "\n";
    }
  }
  return out;
}

JacobianReport check_jacobians(const ceres::CostFunction& cost, const std::vector<CheckedBlock>& blocks, double step) {
  JacobianReport report;
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  if (sizes.size() != blocks.size()) {
    report.error = "the cost function has " + std::to_string(sizes.size()) + " parameter blocks, " +
                   std::to_string(blocks.size()) + " given";
    return report;
  }
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    if (blocks[i].kind == StateBlock::kPose && sizes[i] != 7) {
      report.error = "block " + std::to_string(i) + " is a pose but the cost function's block has " +
                     std::to_string(sizes[i]) + " values (7 expected)";
      return report;
    }
  }
  const int m = cost.num_residuals();
  std::vector<const double*> parameters;
  for (const CheckedBlock& b : blocks) parameters.push_back(b.values);

  Eigen::VectorXd residual(m);
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> ambient(blocks.size());
  std::vector<double*> jacobians(blocks.size());
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    ambient[i].resize(m, sizes[i]);
    jacobians[i] = ambient[i].data();
  }
  if (!cost.Evaluate(parameters.data(), residual.data(), jacobians.data())) {
    report.error = "Evaluate() failed at the given values";
    return report;
  }

  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const int n = sizes[i];
    const int t = tangent_size(blocks[i], n);
    JacobianBlockReport b;
    if (blocks[i].kind == StateBlock::kPose) {
      b.analytic = ambient[i] * se3_plus_jacobian(blocks[i].values);
    } else {
      b.analytic = ambient[i];
    }
    b.numeric.resize(m, t);
    std::vector<double> moved(static_cast<std::size_t>(n));
    Eigen::VectorXd r_plus(m), r_minus(m);
    for (int k = 0; k < t; ++k) {
      for (const double sign : {1.0, -1.0}) {
        Eigen::VectorXd delta = Eigen::VectorXd::Zero(t);
        delta(k) = sign * step;
        plus(blocks[i], n, delta.data(), moved.data());
        std::vector<const double*> p = parameters;
        p[i] = moved.data();
        if (!cost.Evaluate(p.data(), (sign > 0 ? r_plus : r_minus).data(), nullptr)) {
          report.error = "Evaluate() failed at a step of block " + std::to_string(i);
          report.blocks.clear();
          return report;
        }
      }
      b.numeric.col(k) = (r_plus - r_minus) / (2.0 * step);
    }
    const Eigen::MatrixXd diff = (b.analytic - b.numeric).cwiseAbs();
    b.max_abs_error = diff.size() ? diff.maxCoeff() : 0.0;
    const Eigen::MatrixXd scale = b.numeric.cwiseAbs().cwiseMax(1.0);
    b.max_rel_error = diff.size() ? diff.cwiseQuotient(scale).maxCoeff() : 0.0;
    report.blocks.push_back(std::move(b));
  }
  return report;
}

}  // namespace tether::testing
