// factor/heading_prior: the template factor plugin. Ties the yaw of frames of the window to
// heading measurements (a compass, a dual-antenna GNSS receiver).
//
// Measurements of kind `heading` (AuxMeasurement, from the source) carry [yaw] or [yaw sigma]
// [rad]: the angle of the IMU's x axis in the world's x-y plane, counter-clockwise from world x.
// Each is matched to the window frame nearest in time, within `max_time_offset`; the residual is
//   r = wrap(yaw(R_world_imu) - z) / sigma,
// with a Huber loss of width `huber` sigmas. A plugin
//  - receives measurements in on_measurement() (keep them until their frame exists);
//  - adds Ceres residual blocks on the newest frame's states in on_frame(), through
//    FactorWindow::add_residual (the window owns them and marginalizes them with their frame).
// The pose block is [tx ty tz qx qy qz qw] = T_world_imu; tether/factor/pose_block.hpp (in
// tether::factor_sdk, what a factor plugin links) gives its layout as types.
// Its parameters are declared as modules declare theirs (see modules/template/intensity_filter.cpp):
// a settings struct holds the defaults, a SettingsTable binds each key to its member, the static
// settings_table() returns it (TETHER_MODULE takes the ParamTable from it) and configure() reads the checked section into the struct with read().
#include <tether/factor/pose_block.hpp>
#include <tether/factor_plugin.hpp>
#include <tether/log.hpp>
#include <tether/settings_table.hpp>

#include <ceres/autodiff_cost_function.h>
#include <ceres/loss_function.h>

#include <Eigen/Geometry>

#include <cmath>
#include <deque>

namespace {

using tether::Status;

struct HeadingResidual {
  HeadingResidual(double measured_yaw, double sigma) : yaw(measured_yaw), inverse_sigma(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const Eigen::Matrix<T, 3, 1> x_axis = tether::pose_rotation(pose) * Eigen::Matrix<T, 3, 1>::UnitX();
    const T error = ceres::atan2(x_axis.y(), x_axis.x()) - T(yaw);
    residual[0] = ceres::atan2(ceres::sin(error), ceres::cos(error)) * T(inverse_sigma);  // wrapped to (-pi, pi]
    return true;
  }

  double yaw, inverse_sigma;
};

/// Parameters of factor/heading_prior: each default is written here, and only here.
struct HeadingPriorSettings {
  std::string kind = "heading";   ///< aux measurement kind to consume
  double sigma = 0.05;            ///< [rad] when the measurement carries none
  double max_time_offset = 0.05;  ///< [s] a heading is applied to the nearest frame within this time
  double huber = 3.0;             ///< Huber loss width in sigmas (0: plain least squares)
};

struct Heading {
  double stamp = 0.0, yaw = 0.0, sigma = 0.0;
};

class HeadingPrior : public tether::FactorPlugin {
 public:
  // The parameters, each bound to the member it fills. Built once (a function-local static).
  static const tether::SettingsTable<HeadingPriorSettings>& settings_table() {
    using S = HeadingPriorSettings;
    static const tether::SettingsTable<S> table = [] {
      tether::SettingsTable<S> t;
      t.add("kind", "", "aux measurement kind to consume", &S::kind);
      t.add("sigma", "rad", "standard deviation when the measurement carries none", &S::sigma).range(1e-5, 10.0);
      t.add("max_time_offset", "s", "a heading is applied to the nearest frame within this time", &S::max_time_offset)
          .range(0.0, 10.0);
      t.add("huber", "", "Huber loss width in sigmas (0: plain least squares)", &S::huber).range(0.0, 100.0);
      return t;
    }();
    return table;
  }

  // Checks the section against the table (file, line and key of a mistake) and fills s_.
  Status configure(const tether::Config& params, const tether::ModuleContext&) override {
    return settings_table().read(params, s_);
  }

  void on_measurement(const tether::AuxMeasurement& m) override {
    if (m.kind != s_.kind) return;
    const bool shaped = m.value.size() == 1 || m.value.size() == 2;
    if (!shaped || !m.value.allFinite() || !std::isfinite(m.stamp) || (m.value.size() == 2 && m.value(1) <= 0.0)) {
      if (!warned_) spdlog::warn("heading_prior: a '{}' measurement needs [yaw] or [yaw sigma > 0], finite; skipped", s_.kind);
      warned_ = true;
      return;
    }
    pending_.push_back(Heading{m.stamp, m.value(0), m.value.size() == 2 ? m.value(1) : s_.sigma});
  }

  void on_frame(tether::FactorWindow& window) override {
    const std::size_t n = window.num_frames();
    if (n == 0) return;
    const double newest = window.frame(n - 1).stamp;
    for (auto it = pending_.begin(); it != pending_.end();) {
      const auto [best, best_offset] = tether::nearest_frame(window, it->stamp);
      if (best < n && best_offset <= s_.max_time_offset) {
        auto* cost = new ceres::AutoDiffCostFunction<HeadingResidual, 1, tether::PoseBlock::kSize>(
            new HeadingResidual(it->yaw, it->sigma));
        ceres::LossFunction* loss = s_.huber > 0.0 ? new ceres::HuberLoss(s_.huber) : nullptr;
        window.add_residual(cost, loss, {tether::StateRef{best, tether::StateBlock::kPose}});
        it = pending_.erase(it);
      } else if (it->stamp < newest - s_.max_time_offset) {
        it = pending_.erase(it);  // its frame is gone, or never came
      } else {
        ++it;  // newer than every frame: wait for one
      }
    }
  }

 private:
  HeadingPriorSettings s_;
  std::deque<Heading> pending_;
  bool warned_ = false;
};

}  // namespace

TETHER_MODULE(tether::FactorPlugin, HeadingPrior, "heading_prior", "0.1.0",
              "yaw prior from heading measurements (a compass), with a Huber loss (template factor plugin)")
