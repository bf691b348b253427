#include <tether/lie.hpp>
#include <tether/registration.hpp>

#include <Eigen/Cholesky>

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

}  // namespace tether
