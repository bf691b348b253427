#include <tether/engine/estimator/registration_factor.hpp>
#include <tether/factor/se3_manifold.hpp>
#include <tether/lie.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>

namespace tether {

Matrix6 se3_adjoint(const Isometry3& T) {
  Matrix6 Ad = Matrix6::Zero();
  const Matrix3 R = T.linear();
  Ad.topLeftCorner<3, 3>() = R;
  Ad.bottomLeftCorner<3, 3>() = skew(Vector3(T.translation())) * R;
  Ad.bottomRightCorner<3, 3>() = R;
  return Ad;
}

RegistrationFactor::RegistrationFactor(const RegistrationBackend& backend, std::shared_ptr<const TargetModel> target,
                                       std::shared_ptr<const SourceModel> source, bool unary,
                                       const RegistrationFactorSettings& settings)
    : backend_(backend), target_(std::move(target)), source_(std::move(source)), unary_(unary), settings_(settings) {
  set_num_residuals(7);
  mutable_parameter_block_sizes()->assign(unary_ ? 1 : 2, 7);
}

RegistrationLinearization RegistrationFactor::linearize(const Isometry3& T_target_source, const RegistrationTerms& terms,
                                                        const RegistrationFactorSettings& settings) {
  RegistrationLinearization lin;
  lin.T_target_source = T_target_source;
  lin.terms = terms;
  if (terms.inliers == 0 || !terms.hessian.allFinite() || !terms.gradient.allFinite() || !std::isfinite(terms.cost)) {
    return lin;  // no overlap: the factor contributes nothing
  }
  const Matrix6 H = 0.5 * (terms.hessian + terms.hessian.transpose());
  // Rotation [rad] and translation [m] do not share a unit: a rotation moves points by their
  // range, so the rotation block is the translation block times about range^2. The eigen-analysis
  // runs on S H S with S = diag(1/L, 1/L, 1/L, 1, 1, 1), L^2 = tr(H_rot) / tr(H_trans), where
  // every direction is in metres of point displacement and the floor compares like with like.
  const double trace_t = H.bottomRightCorner<3, 3>().trace();
  const double trace_r = H.topLeftCorner<3, 3>().trace();
  const double L = trace_t > 0.0 && trace_r > 0.0 ? std::sqrt(trace_r / trace_t) : 1.0;
  Vector6 S = Vector6::Ones();
  S.head<3>().setConstant(1.0 / L);
  const Matrix6 H_scaled = S.asDiagonal() * H * S.asDiagonal();
  const Vector6 g_scaled = S.cwiseProduct(terms.gradient);
  const Eigen::SelfAdjointEigenSolver<Matrix6> eigen(H_scaled);
  lin.eigenvalues = eigen.eigenvalues();
  lin.eigenvectors = eigen.eigenvectors();
  lin.length_scale = L;
  const double lambda_max = lin.eigenvalues(5);
  if (!(lambda_max > 0.0)) return lin;
  const double w = settings.weight;
  double explained = 0.0;
  for (int k = 0; k < 6; ++k) {
    const double lambda = lin.eigenvalues(k);
    if (lambda < settings.eigen_floor * lambda_max || lambda <= 0.0) continue;
    const Vector6 v = lin.eigenvectors.col(k);
    // With H = S^-1 (sum lambda v v^T) S^-1, row k is sqrt(w lambda / 2) (S^-1 v)^T, so that
    // A^T A = w H / 2 on the kept directions...
    lin.A.row(k) = std::sqrt(0.5 * w * lambda) * v.cwiseQuotient(S).transpose();
    // ...and b_k = sqrt(w / (2 lambda)) v^T S g, so that A^T b = w g / 2 there.
    lin.b(k) = std::sqrt(0.5 * w / lambda) * v.dot(g_scaled);
    explained += lin.b(k) * lin.b(k);
    ++lin.rank;
  }
  // |b|^2 + b_rest^2 = w c. The quadratic model's minimum can dip below zero when H
  // underestimates the curvature; then the rest is zero.
  lin.b_rest = std::sqrt(std::max(0.0, w * terms.cost - explained));
  return lin;
}

Isometry3 RegistrationFactor::relative_pose(double const* const* parameters) const {
  const Isometry3 T_world_source = pose_from_block(parameters[unary_ ? 0 : 1]);
  if (unary_) return T_world_source;
  return pose_from_block(parameters[0]).inverse() * T_world_source;
}

// With mutex_ held: re-evaluates the backend at T_target_source when there is no linearization,
// or when it moved beyond the thresholds and `allow_backend`; returns the tangent offset of
// T_target_source from the linearization point.
Vector6 RegistrationFactor::update_locked(const Isometry3& T_target_source, bool allow_backend) const {
  if (has_linearization_) {
    const Vector6 xi = se3_log(linearization_.T_target_source.inverse() * T_target_source);
    const bool close =
        xi.head<3>().norm() < settings_.relinearize_rotation && xi.tail<3>().norm() < settings_.relinearize_translation;
    if (close || !allow_backend) return xi;
  }
  RegistrationTerms terms;
  const Status status = backend_.evaluate(*target_, *source_, T_target_source, terms);
  ++evaluations_;
  if (!status) {
    ++failures_;
    terms = RegistrationTerms{};  // a failed evaluation contributes nothing rather than garbage
  }
  linearization_ = linearize(T_target_source, terms, settings_);
  has_linearization_ = true;
  return Vector6::Zero();
}

bool RegistrationFactor::relinearize(double const* const* parameters) {
  const Isometry3 T_target_source = relative_pose(parameters);
  std::lock_guard<std::mutex> lock(mutex_);
  const std::size_t before = evaluations_;
  update_locked(T_target_source, true);
  return evaluations_ != before;
}

void RegistrationFactor::set_frozen(bool frozen) {
  std::lock_guard<std::mutex> lock(mutex_);
  frozen_ = frozen;
}

bool RegistrationFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Isometry3 T_target_source = relative_pose(parameters);
  RegistrationLinearization lin;
  Vector6 xi;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    xi = update_locked(T_target_source, !frozen_);
    lin = linearization_;
  }

  Eigen::Map<Eigen::Matrix<double, 7, 1>> r(residuals);
  r.head<6>() = lin.A * xi + lin.b;
  r(6) = lin.b_rest;
  if (jacobians == nullptr) return true;

  // d xi / d delta_source = I; d xi / d delta_target = -Ad(T_target_source^-1) (first order).
  Eigen::Matrix<double, 7, 6> J_source = Eigen::Matrix<double, 7, 6>::Zero();
  J_source.topRows<6>() = lin.A;
  const int source_index = unary_ ? 0 : 1;
  if (jacobians[source_index] != nullptr) ambient_pose_jacobian<7>(parameters[source_index], J_source, jacobians[source_index]);
  if (!unary_ && jacobians[0] != nullptr) {
    const Eigen::Matrix<double, 7, 6> J_target = -J_source * se3_adjoint(T_target_source.inverse());
    ambient_pose_jacobian<7>(parameters[0], J_target, jacobians[0]);
  }
  return true;
}

void RegistrationFactor::seed(const Isometry3& T_target_source, const RegistrationTerms& terms) {
  std::lock_guard<std::mutex> lock(mutex_);
  linearization_ = linearize(T_target_source, terms, settings_);
  has_linearization_ = true;
}

RegistrationLinearization RegistrationFactor::last_linearization() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return linearization_;
}

std::size_t RegistrationFactor::backend_evaluations() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return evaluations_;
}

std::size_t RegistrationFactor::failures() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return failures_;
}

}  // namespace tether
