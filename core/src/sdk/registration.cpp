#include <tether/lie.hpp>
#include <tether/registration.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace tether {

Result<AlignResult> RegistrationBackend::align(const TargetModel& target, const SourceModel& source, const Isometry3& T_init,
                                               const AlignSettings& settings) const {
  AlignResult result;
  result.T_target_source = T_init;
  Status status = evaluate(target, source, result.T_target_source, result.terms);
  if (!status) return status;
  if (result.terms.inliers == 0) {
    return Status::error(Status::Code::kInsufficientData, "no correspondences between source and target at the initial pose");
  }

  double lambda = settings.initial_lambda;
  for (int iteration = 0; iteration < settings.max_iterations; ++iteration) {
    result.iterations = iteration + 1;
    bool accepted = false;
    // Levenberg-Marquardt: retry with more damping until the cost goes down.
    for (int attempt = 0; attempt < 10 && !accepted; ++attempt) {
      Matrix6 H = result.terms.hessian;
      H.diagonal().array() += lambda * (1.0 + H.diagonal().array());
      const Vector6 delta = H.ldlt().solve(-result.terms.gradient);
      if (!delta.allFinite()) return Status::error(Status::Code::kDegenerate, "the registration Hessian is singular");
      const Isometry3 T_candidate = result.T_target_source * se3_exp(delta);
      RegistrationTerms candidate;
      status = evaluate(target, source, T_candidate, candidate);
      if (!status) return status;
      if (candidate.inliers > 0 && candidate.cost <= result.terms.cost) {
        result.T_target_source = T_candidate;
        result.terms = candidate;
        lambda = std::max(lambda / 10.0, 1e-12);
        accepted = true;
        if (delta.head<3>().norm() < settings.rotation_epsilon && delta.tail<3>().norm() < settings.translation_epsilon) {
          result.converged = true;
          return result;
        }
      } else {
        lambda *= 10.0;
      }
    }
    // No step lowers the cost: we are at a minimum as far as the model can tell.
    if (!accepted) {
      result.converged = true;
      return result;
    }
  }
  return result;
}

Status RegistrationBackend::save_target(const TargetModel&, std::ostream&) const {
  return Status::error(Status::Code::kUnsupported, "this backend does not serialize targets");
}

Result<std::shared_ptr<const TargetModel>> RegistrationBackend::load_target(std::istream&) const {
  return Status::error(Status::Code::kUnsupported, "this backend does not serialize targets");
}

Status check_registration_cloud(const std::vector<Eigen::Vector3f>& points, std::size_t min_points, const std::string& what) {
  if (points.empty()) return Status::error(Status::Code::kInsufficientData, what + " cloud is empty");
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      return Status::error(Status::Code::kInvalidArgument,
                           what + " point " + std::to_string(i) + " is not finite (NaN or Inf); drop such points first");
    }
  }
  if (points.size() < min_points) {
    return Status::error(Status::Code::kInsufficientData, what + " cloud has " + std::to_string(points.size()) +
                                                              " points; at least " + std::to_string(min_points) + " are needed");
  }
  // The spread of the whole cloud: a line or a single location has no surface to register to.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p.cast<double>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    scatter += d * d.transpose();
  }
  scatter /= static_cast<double>(points.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d values = solver.eigenvalues();
  const double scale = 1.0 + mean.squaredNorm();
  if (values[2] <= 1e-12 * scale) {
    return Status::error(Status::Code::kDegenerate, what + " cloud: all points are identical");
  }
  if (values[1] <= 1e-8 * values[2]) {
    return Status::error(Status::Code::kDegenerate, what + " cloud: all points are collinear");
  }
  return Status::ok();
}

}  // namespace tether
