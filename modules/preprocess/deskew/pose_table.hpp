// The sweep's motion as a table of poses T_ref_t at uniform time steps, interpolated per point.
//
// Between two nodes k and k+1 (step h) the pose is
//   R(t) = R_k Exp(s delta_k),   p(t) = p_k + s (p_{k+1} - p_k),   s = (t - t_k) / h,
// with delta_k = Log(R_k^T R_{k+1}): the geodesic at constant body rate and a straight line.
// Against the motion the nodes were sampled from, the error inside a step is at most
//   rotation:    |alpha| h^2 / 8 for an angular acceleration alpha, or |d omega| h / 4 when the
//                rate jumps by d omega inside the step (IMU rates are held piecewise constant);
//   translation: |a| h^2 / 8 for an acceleration a (in the reference frame).
// At h = 0.1 ms, 300 rad/s^2 and 20 m/s^2 that is 4e-7 rad and 3e-8 m; a 1.5 rad/s jump between
// two IMU samples gives 4e-5 rad (0.8 mm at 20 m) in the one step that holds it. A constant body
// rate and a constant velocity are reproduced exactly (to the series below).
// Exp is applied to the point as x + phi x x + 0.5 phi x (phi x x): third order, |phi|^3 / 6
// relative (2e-11 at 5 rad/s, h = 0.1 ms). Points before the first / after the last node continue
// the end step's motion (constant body rate and velocity) with an exact exponential.
#pragma once

#include <tether/lie.hpp>
#include <tether/types.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <vector>

namespace tether::deskew {

class PoseTable {
 public:
  /// Node times t0 + k h for k = 0..steps, and their poses (filled with set()). steps >= 1; h may be
  /// 0 (a sweep at one instant), then every point gets node 0's pose.
  void reset(double t0, double h, std::size_t steps) {
    t0_ = t0;
    h_ = h;
    inv_h_ = h > 0.0 ? 1.0 / h : 0.0;
    R_.resize(steps + 1);
    p_.resize(steps + 1);
    delta_.resize(steps);
    dp_.resize(steps);
  }
  std::size_t steps() const { return delta_.size(); }
  double node_time(std::size_t k) const { return t0_ + static_cast<double>(k) * h_; }
  void set(std::size_t k, const Isometry3& T_ref_t) {
    R_[k] = T_ref_t.linear();
    p_[k] = T_ref_t.translation();
  }
  /// Derives the per-step increments once every node is set.
  void finish() {
    for (std::size_t k = 0; k < delta_.size(); ++k) {
      delta_[k] = so3_log(Matrix3(R_[k].transpose() * R_[k + 1]));
      dp_[k] = p_[k + 1] - p_[k];
    }
  }

  /// T_ref_t * x for a point x measured at time t [s].
  Vector3 apply(double t, const Vector3& x) const {
    double s;
    const std::size_t k = locate(t, s);
    if (s >= 0.0 && s <= 1.0) {
      const Vector3 phi = s * delta_[k];
      const Vector3 c1 = phi.cross(x);
      const Vector3 w = x + c1 + 0.5 * phi.cross(c1);
      return R_[k] * w + p_[k] + s * dp_[k];
    }
    // Extrapolation beyond the table (bounded by the caller): the end step's motion continued.
    return R_[k] * (so3_exp(Vector3(s * delta_[k])) * x) + p_[k] + s * dp_[k];
  }

  /// T_ref_t with an exact exponential.
  Isometry3 pose(double t) const {
    double s;
    const std::size_t k = locate(t, s);
    Isometry3 T = Isometry3::Identity();
    T.linear() = R_[k] * so3_exp(Vector3(s * delta_[k])).toRotationMatrix();
    T.translation() = p_[k] + s * dp_[k];
    return T;
  }

  /// Left-multiplies every node by T (T * T_ref_t), e.g. to change the reference frame.
  void premultiply(const Isometry3& T) {
    for (std::size_t k = 0; k < R_.size(); ++k) {
      R_[k] = T.linear() * R_[k];
      p_[k] = T.linear() * p_[k] + T.translation();
    }
    finish();
  }

 private:
  // The step that holds t (the first / last one outside the table) and t's fraction of it.
  std::size_t locate(double t, double& s) const {
    const double u = (t - t0_) * inv_h_;
    const std::size_t last = delta_.size() - 1;
    const std::size_t k = u <= 0.0 ? 0 : u >= static_cast<double>(last) ? last : static_cast<std::size_t>(u);
    s = u - static_cast<double>(k);
    return k;
  }

  double t0_ = 0.0, h_ = 0.0, inv_h_ = 0.0;
  std::vector<Matrix3> R_;
  std::vector<Vector3> p_;
  std::vector<Vector3> delta_;
  std::vector<Vector3> dp_;
};

}  // namespace tether::deskew
