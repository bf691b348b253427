#include "integrity.hpp"

#include <tether/log.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>

namespace tether {

bool IntegrityMonitor::pins_horizontal(const Matrix6& information, const Matrix3& R_world_imu, double ratio) {
  const Eigen::Matrix2d I = (R_world_imu * information.bottomRightCorner<3, 3>() * R_world_imu.transpose()).topLeftCorner<2, 2>();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> e(0.5 * (I + I.transpose()));
  return e.eigenvalues()(1) > 0.0 && e.eigenvalues()(0) >= ratio * e.eigenvalues()(1);
}

double IntegrityMonitor::position_sigma(const std::optional<Matrix6>& covariance) {
  if (!covariance) return std::numeric_limits<double>::infinity();
  const Eigen::SelfAdjointEigenSolver<Matrix3> e(covariance->bottomRightCorner<3, 3>());
  return std::sqrt(std::max(0.0, e.eigenvalues()(2)));
}

double IntegrityMonitor::allowance(const IntegrityFrame& newest, const IntegrityFrame* previous,
                                   const RegistrationInformation& information, bool map_pins, double gap) {
  if (map_pins) {
    dead_reckoning_ = odometry_ = gap_ = 0.0;
    return 0.0;
  }
  const double dt = previous ? newest.stamp - previous->stamp : 0.0;
  if (gap > 0.0) gap_ += settings_.integrity_speed * gap;
  if (!pins_horizontal(information.map + information.scans, newest.T_world_imu.linear(), settings_.integrity_ratio))
    dead_reckoning_ += dt;
  if (previous)
    odometry_ += settings_.integrity_drift * (newest.T_world_imu.translation() - previous->T_world_imu.translation()).norm();
  return 0.5 * settings_.integrity_acceleration * dead_reckoning_ * dead_reckoning_ + odometry_ + gap_;
}

TrackingStatus IntegrityMonitor::check(TrackingStatus status, const IntegrityFrame& newest, const IntegrityFrame* previous,
                                       const RegistrationInformation& information, const std::optional<Matrix6>& covariance,
                                       double gap) {
  if (lost_) return TrackingStatus::kLost;
  const bool map_pins = status == TrackingStatus::kTrackingOnMap &&
                        pins_horizontal(information.map, newest.T_world_imu.linear(), settings_.integrity_ratio);
  const double extra = allowance(newest, previous, information, map_pins, gap);
  const double window_sigma = position_sigma(covariance);
  const double sigma = std::hypot(window_sigma, extra);
  if (settings_.lost_sigma > 0.0 && sigma > settings_.lost_sigma) {
    spdlog::info(
        "frame {} ({:.2f} s): position uncertainty {:.2f} m (window {:.2f} m, unmodelled {:.2f} m) > estimator.lost_sigma "
        "{:.2f} m: lost",
        newest.index, newest.stamp, sigma, window_sigma, extra, settings_.lost_sigma);
    lost_ = true;
    return TrackingStatus::kLost;
  }
  if (status == TrackingStatus::kTrackingOnMap && !(sigma <= settings_.on_map_sigma)) status = TrackingStatus::kDegraded;
  if (!footprint_ || !(settings_.lost_after > 0.0) || status == TrackingStatus::kDegraded) return status;
  const Vector3 p = newest.T_world_imu.translation();
  if (status != TrackingStatus::kTrackingOffMap || !footprint_->contains(p.x(), p.y())) {
    off_map_since_ = std::numeric_limits<double>::quiet_NaN();
    return status;
  }
  if (std::isnan(off_map_since_)) off_map_since_ = newest.stamp;
  if (newest.stamp - off_map_since_ < settings_.lost_after) return status;
  lost_ = true;
  return TrackingStatus::kLost;
}

}  // namespace tether
