// A FactorWindow of given frames that keeps what a factor plugin adds, for unit tests of a
// plugin's residuals without an estimator:
//
//   tether::testing::FakeWindow window;
//   window.frames = {frame(0.0, T0), frame(0.1, T1)};
//   plugin->on_measurement(m);
//   plugin->on_frame(window);
//   ASSERT_EQ(window.added.size(), 1u);   // then evaluate window.added[0].cost, or check_jacobians() it
//
// Part of tether::testing (installed); it owns the cost and loss functions it was given.
#pragma once

#include <tether/factor/pose_block.hpp>
#include <tether/factor_plugin.hpp>

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <memory>
#include <vector>

namespace tether::testing {

class FakeWindow : public FactorWindow {
 public:
  struct Added {
    std::unique_ptr<ceres::CostFunction> cost;
    std::unique_ptr<ceres::LossFunction> loss;  ///< null: squared loss
    std::vector<StateRef> states;
  };

  std::vector<WindowFrame> frames;  ///< oldest first, as the estimator's window
  std::vector<Added> added;         ///< every residual the plugin added, in order

  std::size_t refused = 0;          ///< residuals refused (a state outside the window, sizes that disagree)

  std::size_t num_frames() const override { return frames.size(); }
  WindowFrame frame(std::size_t i) const override { return frames.at(i); }
  /// As the estimator's window: takes ownership in every case; refuses (and counts) what it would refuse.
  bool add_residual(ceres::CostFunction* cost, ceres::LossFunction* loss, const std::vector<StateRef>& states) override {
    Added a{std::unique_ptr<ceres::CostFunction>(cost), std::unique_ptr<ceres::LossFunction>(loss), states};
    bool valid = cost != nullptr && states.size() == cost->parameter_block_sizes().size();
    for (std::size_t k = 0; valid && k < states.size(); ++k) {
      valid = states[k].frame < frames.size() && cost->parameter_block_sizes()[k] == block_size(states[k].block);
    }
    if (!valid) {
      ++refused;
      return false;
    }
    added.push_back(std::move(a));
    return true;
  }
};

/// A window frame at `stamp` with pose `T_world_imu` (velocity and bias zero).
inline WindowFrame window_frame(double stamp, const Isometry3& T_world_imu) {
  WindowFrame f;
  f.stamp = stamp;
  f.T_world_imu = T_world_imu;
  return f;
}

}  // namespace tether::testing
