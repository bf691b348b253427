#include <tether/engine/estimator/marginalization.hpp>
#include <tether/factor/se3_manifold.hpp>
#include <tether/lie.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <map>

namespace tether {

namespace {

// Tangent difference of block `x` to `x_lin`.
void block_minus(const BlockRef& block, const double* x, const double* x_lin, double* d) {
  if (block.kind == BlockKind::kPose) {
    const Vector6 xi = se3_log(pose_from_block(x_lin).inverse() * pose_from_block(x));
    std::copy(xi.data(), xi.data() + 6, d);
  } else {
    for (int i = 0; i < block.size; ++i) d[i] = x[i] - x_lin[i];
  }
}

}  // namespace

LinearPriorFactor::LinearPriorFactor(std::vector<BlockRef> blocks, Eigen::MatrixXd A, Eigen::VectorXd b)
    : blocks_(std::move(blocks)), A_(std::move(A)), b_(std::move(b)) {
  set_num_residuals(static_cast<int>(b_.size()));
  for (const BlockRef& block : blocks_) {
    mutable_parameter_block_sizes()->push_back(block.size);
    x_lin_.emplace_back(block.data, block.data + block.size);
  }
}

bool LinearPriorFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  Eigen::VectorXd d(A_.cols());
  int offset = 0;
  for (std::size_t k = 0; k < blocks_.size(); ++k) {
    block_minus(blocks_[k], parameters[k], x_lin_[k].data(), d.data() + offset);
    offset += blocks_[k].tangent_size();
  }
  Eigen::Map<Eigen::VectorXd> r(residuals, b_.size());
  r = A_ * d + b_;
  if (jacobians == nullptr) return true;
  offset = 0;
  for (std::size_t k = 0; k < blocks_.size(); ++k) {
    const BlockRef& block = blocks_[k];
    const int t = block.tangent_size();
    if (jacobians[k] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[k], b_.size(), block.size);
      if (block.kind == BlockKind::kPose) {
        // d d / d xi ~= I near the linearization point; to ambient through the manifold.
        J = A_.middleCols(offset, 6) * se3_minus_jacobian(parameters[k]);
      } else {
        J = A_.middleCols(offset, t);
      }
    }
    offset += t;
  }
  return true;
}

Result<Marginalization> marginalize(const std::vector<FactorRecord>& factors, const std::vector<double*>& marginalized,
                                    double eigen_floor) {
  Marginalization out;
  const auto is_marginalized = [&](const double* p) {
    return std::find(marginalized.begin(), marginalized.end(), p) != marginalized.end();
  };

  // Ordering: marginalized blocks first, then the kept ones in order of appearance.
  std::vector<BlockRef> order;
  std::map<const double*, int> offset_of;
  int marginalized_dims = 0;
  const auto add_block = [&](const BlockRef& block) {
    if (offset_of.count(block.data)) return;
    order.push_back(block);
    offset_of[block.data] = -1;
  };
  std::vector<const FactorRecord*> used;
  for (const FactorRecord& f : factors) {
    if (std::any_of(f.blocks.begin(), f.blocks.end(), [&](const BlockRef& b) { return is_marginalized(b.data); })) {
      used.push_back(&f);
    }
  }
  for (const FactorRecord* f : used) {
    for (const BlockRef& b : f->blocks) {
      if (is_marginalized(b.data)) add_block(b);
    }
  }
  for (const BlockRef& b : order) marginalized_dims += b.tangent_size();
  const std::size_t first_kept = order.size();
  for (const FactorRecord* f : used) {
    for (const BlockRef& b : f->blocks) add_block(b);
  }
  int total = 0;
  for (const BlockRef& b : order) {
    offset_of[b.data] = total;
    total += b.tangent_size();
  }
  out.factors_used = used.size();
  out.marginalized_dims = marginalized_dims;
  out.kept_dims = total - marginalized_dims;
  if (used.empty() || out.kept_dims == 0) return out;

  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(total, total);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(total);
  for (const FactorRecord* f : used) {
    const int m = f->cost->num_residuals();
    std::vector<const double*> params;
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> ambient;
    std::vector<double*> jacobian_ptrs;
    for (const BlockRef& b : f->blocks) {
      params.push_back(b.data);
      ambient.emplace_back(m, b.size);
    }
    for (auto& J : ambient) jacobian_ptrs.push_back(J.data());
    Eigen::VectorXd r(m);
    if (!f->cost->Evaluate(params.data(), r.data(), jacobian_ptrs.data())) {
      return Status::error(Status::Code::kInternal, "marginalization: a factor failed to evaluate");
    }
    // Tangent Jacobians.
    std::vector<Eigen::MatrixXd> tangent;
    for (std::size_t k = 0; k < f->blocks.size(); ++k) {
      const BlockRef& b = f->blocks[k];
      if (b.kind == BlockKind::kPose) {
        tangent.push_back(ambient[k] * se3_plus_jacobian(b.data));
      } else {
        tangent.push_back(ambient[k]);
      }
    }
    // A robust loss scales residual and Jacobian by sqrt(rho'(s)) (first-order correction).
    if (f->loss) {
      double rho[3];
      f->loss->Evaluate(r.squaredNorm(), rho);
      const double scale = std::sqrt(std::max(rho[1], 0.0));
      r *= scale;
      for (auto& J : tangent) J *= scale;
    }
    if (!r.allFinite()) return Status::error(Status::Code::kInternal, "marginalization: non-finite residual");
    for (std::size_t a = 0; a < f->blocks.size(); ++a) {
      const int oa = offset_of[f->blocks[a].data];
      g.segment(oa, tangent[a].cols()) += tangent[a].transpose() * r;
      for (std::size_t c = 0; c < f->blocks.size(); ++c) {
        const int oc = offset_of[f->blocks[c].data];
        H.block(oa, oc, tangent[a].cols(), tangent[c].cols()) += tangent[a].transpose() * tangent[c];
      }
    }
  }
  if (!H.allFinite()) return Status::error(Status::Code::kInternal, "marginalization: non-finite Hessian");

  // Schur complement with a pseudo-inverse of the marginalized block (it may be rank deficient).
  const int mdim = marginalized_dims, kdim = out.kept_dims;
  const Eigen::MatrixXd Hmm = 0.5 * (H.topLeftCorner(mdim, mdim) + H.topLeftCorner(mdim, mdim).transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig_m(Hmm);
  const double max_m = std::max(eig_m.eigenvalues().maxCoeff(), 0.0);
  Eigen::VectorXd inv_m = Eigen::VectorXd::Zero(mdim);
  for (int i = 0; i < mdim; ++i) {
    const double l = eig_m.eigenvalues()(i);
    if (l > eigen_floor * max_m && l > 0.0) inv_m(i) = 1.0 / l;
  }
  const Eigen::MatrixXd Hmm_inv = eig_m.eigenvectors() * inv_m.asDiagonal() * eig_m.eigenvectors().transpose();
  const Eigen::MatrixXd Hkm = H.bottomLeftCorner(kdim, mdim);
  Eigen::MatrixXd Hs = H.bottomRightCorner(kdim, kdim) - Hkm * Hmm_inv * Hkm.transpose();
  const Eigen::VectorXd gs = g.tail(kdim) - Hkm * Hmm_inv * g.head(mdim);
  Hs = 0.5 * (Hs + Hs.transpose());

  // 0.5 |A d + b|^2 with A^T A = Hs and A^T b = gs.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Hs);
  const double max_k = std::max(eig.eigenvalues().maxCoeff(), 0.0);
  std::vector<int> kept;
  for (int i = 0; i < kdim; ++i) {
    if (eig.eigenvalues()(i) > eigen_floor * max_k && eig.eigenvalues()(i) > 0.0) kept.push_back(i);
  }
  if (kept.empty()) return out;
  Eigen::MatrixXd A(kept.size(), kdim);
  Eigen::VectorXd b(kept.size());
  for (std::size_t row = 0; row < kept.size(); ++row) {
    const double l = eig.eigenvalues()(kept[row]);
    const Eigen::VectorXd v = eig.eigenvectors().col(kept[row]);
    A.row(row) = std::sqrt(l) * v.transpose();
    b(row) = v.dot(gs) / std::sqrt(l);
  }
  std::vector<BlockRef> kept_blocks(order.begin() + static_cast<long>(first_kept), order.end());
  out.prior = std::make_shared<LinearPriorFactor>(std::move(kept_blocks), std::move(A), std::move(b));
  return out;
}

}  // namespace tether
