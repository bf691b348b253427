#include "window_frame.hpp"

#include <algorithm>
#include <utility>

namespace tether::window {

namespace {

// A diagonal prior 0.5 |(x [-] x0) / sigma|^2 on one block.
Factor diagonal_prior(const BlockRef& block, const Eigen::VectorXd& sigma) {
  const Eigen::MatrixXd A = sigma.cwiseInverse().asDiagonal();
  Factor p;
  p.type = FactorType::kPrior;
  p.record.cost = std::make_shared<LinearPriorFactor>(std::vector<BlockRef>{block}, A, Eigen::VectorXd::Zero(sigma.size()));
  p.record.blocks = {block};
  return p;
}

}  // namespace

Factor bias_random_walk_factor(const ImuNoiseSettings& noise, Frame& prev, Frame& next) {
  const double dt = std::max(next.stamp - prev.stamp, 1e-3);
  Factor f;
  f.type = FactorType::kBias;
  f.record.cost = std::make_shared<ImuBiasRandomWalkFactor>(noise, dt);
  f.record.blocks = {bias_ref(prev), bias_ref(next)};
  return f;
}

std::vector<Factor> hold_priors(Frame& prev, Frame& next) {
  Isometry3 T = prev.T();
  T.translation() += prev.v() * (next.stamp - prev.stamp);
  pose_to_block(T, next.pose);
  std::copy(prev.vel, prev.vel + 3, next.vel);
  std::copy(prev.bias, prev.bias + 6, next.bias);
  Eigen::VectorXd pose_sigma(6);
  pose_sigma << 0.5, 0.5, 0.5, 2.0, 2.0, 2.0;
  std::vector<Factor> out;
  out.push_back(diagonal_prior(pose_ref(next), pose_sigma));
  out.push_back(diagonal_prior(vel_ref(next), Eigen::VectorXd::Constant(3, 2.0)));
  return out;
}

std::vector<Factor> initial_priors(const EstimatorSettings& settings, Frame& f) {
  Eigen::VectorXd pose_sigma(6);
  pose_sigma << Eigen::Vector3d::Constant(settings.init_rotation_sigma), Eigen::Vector3d::Constant(settings.init_position_sigma);
  Eigen::VectorXd bias_sigma(6);
  bias_sigma << Eigen::Vector3d::Constant(settings.init_acc_bias_sigma), Eigen::Vector3d::Constant(settings.init_gyro_bias_sigma);
  std::vector<Factor> out;
  out.push_back(diagonal_prior(pose_ref(f), pose_sigma));
  out.push_back(diagonal_prior(vel_ref(f), Eigen::VectorXd::Constant(3, settings.init_velocity_sigma)));
  out.push_back(diagonal_prior(bias_ref(f), bias_sigma));
  return out;
}

}  // namespace tether::window
