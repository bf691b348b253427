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

struct PendingFix {
  double stamp = 0.0;
  Vector3 position = Vector3::Zero();
  Vector3 sigma = Vector3::Ones();
};

class PositionPrior : public FactorPlugin {
 public:
  static ParamTable parameters() {
    ParamTable t;
    t.add_string("kind", "position", "aux measurement kind to consume");
    t.add_double("sigma", 1.0, "m", "standard deviation per axis when the measurement carries none").range(1e-4, 1e4);
    t.add_double_list("lever_arm", {0.0, 0.0, 0.0}, "m", "antenna position in the IMU frame").size(3);
    t.add_double("max_time_offset", 0.05, "s", "a fix is applied to the nearest frame within this time").range(0.0, 10.0);
    t.add_double("huber", 3.0, "", "Huber loss width in sigmas (0: plain least squares)").range(0.0, 100.0);
    t.add_int("max_pending", 100, "", "fixes kept while they wait for their frame").range(1, 100000);
    return t;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    try {
      kind_ = params.get<std::string>("kind");
      default_sigma_ = params.get<double>("sigma");
      const std::vector<double> lever = params.get<std::vector<double>>("lever_arm");
      lever_ = Vector3(lever[0], lever[1], lever[2]);
      max_offset_ = params.get<double>("max_time_offset");
      huber_ = params.get<double>("huber");
      max_pending_ = static_cast<std::size_t>(params.get<int>("max_pending"));
    } catch (const ConfigError& e) {
      return Status::error(Status::Code::kInvalidArgument, e.what());
    }
    return Status::ok();
  }

  void on_measurement(const AuxMeasurement& m) override {
    if (m.kind != kind_) return;
    PendingFix fix;
    fix.stamp = m.stamp;
    const Eigen::Index n = m.value.size();
    if ((n != 3 && n != 4 && n != 6) || !m.value.allFinite() || !std::isfinite(m.stamp)) {
      warn_once(bad_warned_, "a '" + kind_ +
                                 "' measurement needs [x y z], [x y z sigma] or [x y z sx sy sz], all finite; "
                                 "such measurements are skipped");
      ++rejected_;
      return;
    }
    fix.position = m.value.head<3>();
    fix.sigma = n == 3 ? Vector3::Constant(default_sigma_) : n == 4 ? Vector3::Constant(m.value(3)) : Vector3(m.value.tail<3>());
    if ((fix.sigma.array() <= 0.0).any()) {
      warn_once(bad_warned_, "a '" + kind_ + "' measurement has a sigma <= 0; such measurements are skipped");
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
      if (best < n && best_offset <= max_offset_) {
        auto* cost = new ceres::AutoDiffCostFunction<PositionResidual, 3, PoseBlock::kSize>(
            new PositionResidual(it->position, it->sigma, lever_));
        ceres::LossFunction* loss = huber_ > 0.0 ? new ceres::HuberLoss(huber_) : nullptr;
        if (window.add_residual(cost, loss, {StateRef{best, StateBlock::kPose}})) ++applied_;
        it = pending_.erase(it);
      } else if (it->stamp < newest - max_offset_) {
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

  std::string kind_ = "position";
  double default_sigma_ = 1.0;
  Vector3 lever_ = Vector3::Zero();
  double max_offset_ = 0.05;
  double huber_ = 3.0;
  std::size_t max_pending_ = 100;
  std::deque<PendingFix> pending_;
  std::size_t applied_ = 0, dropped_ = 0, rejected_ = 0;
  bool bad_warned_ = false;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::FactorPlugin, tether::PositionPrior, "position_prior", "0.1.0",
              "position prior from aux measurements (GNSS-like fixes), with a lever arm and a Huber loss")
