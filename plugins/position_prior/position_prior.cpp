// factor/position_prior: ties frames of the window to absolute position measurements (a GNSS
// receiver, a total station, a motion-capture marker), the example of the FactorPlugin API.
//
// Measurements of kind `position` carry [x y z] in the world frame [m], optionally followed by
// a standard deviation [m] per axis (one value, or three). Each is matched to the window frame
// nearest in time, within `max_time_offset`; the residual is
//   r = (p_world_imu + R_world_imu * lever_arm - z) / sigma,
// robustified with a Huber loss of width `huber` sigmas, so that a wrong fix (multipath) pulls
// with a bounded force. The frame's own factors and this one are marginalized together when the
// frame leaves the window: the prior keeps acting through the linear prior that replaces them.
//
// A measurement that arrives before its frame waits (up to `max_pending` of them); one that
// matches no frame once a newer frame has passed it is dropped and counted.
#include <tether/factor/pose_block.hpp>
#include <tether/factor_plugin.hpp>
#include <tether/settings_table.hpp>

#include <ceres/autodiff_cost_function.h>
#include <ceres/loss_function.h>

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>

#include <cmath>
#include <deque>

namespace tether {
namespace {

// The residual on one pose block [tx ty tz qx qy qz qw].
struct PositionResidual {
  PositionResidual(const Vector3& measured_position, const Vector3& sigma, const Vector3& lever_arm)
      : measured(measured_position), inverse_sigma(sigma.cwiseInverse()), lever(lever_arm) {}

  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const Eigen::Matrix<T, 3, 1> antenna = pose_translation(pose) + pose_rotation(pose) * lever.cast<T>();
    for (int k = 0; k < 3; ++k) residual[k] = (antenna(k) - T(measured(k))) * T(inverse_sigma(k));
    return true;
  }

  Vector3 measured, inverse_sigma, lever;
};

/// Parameters of factor/position_prior.
struct PositionPriorSettings {
  std::string kind = "position";                    ///< aux measurement kind to consume
  double sigma = 1.0;                               ///< [m] per axis, when the measurement carries none
  std::vector<double> lever_arm = {0.0, 0.0, 0.0};  ///< [m] antenna position in the IMU frame
  double max_time_offset = 0.05;                    ///< [s]
  double huber = 3.0;                               ///< Huber loss width in sigmas (0: plain least squares)
  int max_pending = 100;                            ///< fixes kept while they wait for their frame
};

struct PendingFix {
  double stamp = 0.0;
  Vector3 position = Vector3::Zero();
  Vector3 sigma = Vector3::Ones();
};

class PositionPrior : public FactorPlugin {
 public:
  static const SettingsTable<PositionPriorSettings>& settings_table() {
    using S = PositionPriorSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("kind", "", "aux measurement kind to consume", &S::kind);
      t.add("sigma", "m", "standard deviation per axis when the measurement carries none", &S::sigma).range(1e-4, 1e4);
      t.add("lever_arm", "m", "antenna position in the IMU frame", &S::lever_arm).size(3);
      t.add("max_time_offset", "s", "a fix is applied to the nearest frame within this time", &S::max_time_offset)
          .range(0.0, 10.0);
      t.add("huber", "", "Huber loss width in sigmas (0: plain least squares)", &S::huber).range(0.0, 100.0);
      t.add("max_pending", "", "fixes kept while they wait for their frame", &S::max_pending).range(1, 100000);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status read = settings_table().read(params, s_); !read) return read;
    lever_ = Vector3(s_.lever_arm[0], s_.lever_arm[1], s_.lever_arm[2]);
    max_pending_ = static_cast<std::size_t>(s_.max_pending);
    return Status::ok();
  }

  void on_measurement(const AuxMeasurement& m) override {
    if (m.kind != s_.kind) return;
    PendingFix fix;
    fix.stamp = m.stamp;
    const Eigen::Index n = m.value.size();
    if ((n != 3 && n != 4 && n != 6) || !m.value.allFinite() || !std::isfinite(m.stamp)) {
      warn_once(bad_warned_, "a '" + s_.kind +
                                 "' measurement needs [x y z], [x y z sigma] or [x y z sx sy sz], all finite; "
                                 "such measurements are skipped");
      ++rejected_;
      return;
    }
    fix.position = m.value.head<3>();
    fix.sigma = n == 3 ? Vector3::Constant(s_.sigma) : n == 4 ? Vector3::Constant(m.value(3)) : Vector3(m.value.tail<3>());
    if ((fix.sigma.array() <= 0.0).any()) {
      warn_once(bad_warned_, "a '" + s_.kind + "' measurement has a sigma <= 0; such measurements are skipped");
      ++rejected_;
      return;
    }
    pending_.push_back(fix);
    while (pending_.size() > max_pending_) {
      pending_.pop_front();
      ++dropped_;
    }
  }

  void on_frame(FactorWindow& window) override {
    const std::size_t n = window.num_frames();
    if (n == 0) return;
    const double newest = window.frame(n - 1).stamp;
    for (auto it = pending_.begin(); it != pending_.end();) {
      const auto [best, best_offset] = nearest_frame(window, it->stamp);
      if (best < n && best_offset <= s_.max_time_offset) {
        auto* cost = new ceres::AutoDiffCostFunction<PositionResidual, 3, PoseBlock::kSize>(
            new PositionResidual(it->position, it->sigma, lever_));
        ceres::LossFunction* loss = s_.huber > 0.0 ? new ceres::HuberLoss(s_.huber) : nullptr;
        if (window.add_residual(cost, loss, {StateRef{best, StateBlock::kPose}})) ++applied_;
        it = pending_.erase(it);
      } else if (it->stamp < newest - s_.max_time_offset) {
        ++dropped_;  // its frame is gone or never came (a dropped scan)
        it = pending_.erase(it);
      } else {
        ++it;  // newer than every frame: wait for one
      }
    }
  }

  ~PositionPrior() override {
    if (applied_ + dropped_ + rejected_ > 0) {
      spdlog::info("position_prior: {} fixes applied, {} matched no frame, {} rejected", applied_, dropped_, rejected_);
    }
  }

 private:
  static void warn_once(bool& warned, const std::string& message) {
    if (!warned) spdlog::warn("position_prior: {}", message);
    warned = true;
  }

  PositionPriorSettings s_;
  Vector3 lever_ = Vector3::Zero();
  std::size_t max_pending_ = 100;
  std::deque<PendingFix> pending_;
  std::size_t applied_ = 0, dropped_ = 0, rejected_ = 0;
  bool bad_warned_ = false;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::FactorPlugin, tether::PositionPrior, "position_prior", "0.1.0",
              "position prior from aux measurements (GNSS-like fixes), with a lever arm and a Huber loss")
