#include "spline.hpp"

#include <tether/lie.hpp>

#include <algorithm>
#include <cmath>

namespace tether::sim {

namespace {

// Cumulative basis of the uniform cubic B-spline: B~_j(u) for j = 1..3 and their first and second
// derivatives in u (Qin 2000; Sommer et al. 2020 for the Lie group form).
struct Basis {
  double b[4], db[4], ddb[4];
};

Basis cumulative_basis(double u) {
  const double u2 = u * u, u3 = u2 * u;
  Basis out;
  out.b[0] = 1.0;
  out.b[1] = (5.0 + 3.0 * u - 3.0 * u2 + u3) / 6.0;
  out.b[2] = (1.0 + 3.0 * u + 3.0 * u2 - 2.0 * u3) / 6.0;
  out.b[3] = u3 / 6.0;
  out.db[0] = 0.0;
  out.db[1] = (3.0 - 6.0 * u + 3.0 * u2) / 6.0;
  out.db[2] = (3.0 + 6.0 * u - 6.0 * u2) / 6.0;
  out.db[3] = 3.0 * u2 / 6.0;
  out.ddb[0] = 0.0;
  out.ddb[1] = (-6.0 + 6.0 * u) / 6.0;
  out.ddb[2] = (6.0 - 12.0 * u) / 6.0;
  out.ddb[3] = u;
  return out;
}

}  // namespace

SplineTrajectory::SplineTrajectory(double t0, double dt, std::vector<Vector3> positions,
                                   std::vector<Eigen::Quaterniond> rotations)
    : t0_(t0), dt_(dt), positions_(std::move(positions)), rotations_(std::move(rotations)) {
  deltas_.assign(rotations_.size(), Vector3::Zero());
  for (std::size_t k = 1; k < rotations_.size(); ++k) {
    deltas_[k] = so3_log(Eigen::Quaterniond(rotations_[k - 1].conjugate() * rotations_[k]));
  }
}

void SplineTrajectory::locate(double t, std::size_t& segment, double& u) const {
  const double s = (t - t0_) / dt_;
  const double last = static_cast<double>(num_segments());
  const double clamped = std::clamp(s, 0.0, last);
  double index = std::floor(clamped);
  if (index >= last) index = last - 1.0;
  segment = static_cast<std::size_t>(index);
  u = clamped - index;
}

void SplineTrajectory::pose(double t, Eigen::Quaterniond& q, Vector3& p) const {
  std::size_t s;
  double u;
  locate(t, s, u);
  const Basis B = cumulative_basis(u);
  p = positions_[s];
  q = rotations_[s];
  for (int j = 1; j <= 3; ++j) {
    p += B.b[j] * (positions_[s + j] - positions_[s + j - 1]);
    q = q * so3_exp(Vector3(B.b[j] * deltas_[s + j]));
  }
}

Isometry3 SplineTrajectory::pose(double t) const {
  Eigen::Quaterniond q;
  Vector3 p;
  pose(t, q, p);
  Isometry3 T = Isometry3::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = p;
  return T;
}

Kinematics SplineTrajectory::kinematics(double t) const {
  std::size_t s;
  double u;
  locate(t, s, u);
  const Basis B = cumulative_basis(u);
  Kinematics k;
  k.p_world = positions_[s];
  Eigen::Quaterniond q = rotations_[s];
  Vector3 omega = Vector3::Zero();
  for (int j = 1; j <= 3; ++j) {
    const Vector3 dp = positions_[s + j] - positions_[s + j - 1];
    k.p_world += B.b[j] * dp;
    k.v_world += (B.db[j] / dt_) * dp;
    k.a_world += (B.ddb[j] / (dt_ * dt_)) * dp;
    const Eigen::Quaterniond A = so3_exp(Vector3(B.b[j] * deltas_[s + j]));
    q = q * A;
    // omega_j = A_j^T omega_{j-1} + dB~_j d_j: the body rate of a product of exponentials.
    omega = A.conjugate() * omega + (B.db[j] / dt_) * deltas_[s + j];
  }
  k.q_world_imu = q;
  k.omega_imu = omega;
  return k;
}

SplineTrajectory interpolating_spline(double t0, double dt, const std::vector<Isometry3>& poses, double* max_error) {
  const std::size_t n = poses.size();
  std::vector<Vector3> p(n);
  std::vector<Eigen::Quaterniond> q(n);
  for (std::size_t i = 0; i < n; ++i) {
    p[i] = poses[i].translation();
    q[i] = Eigen::Quaterniond(poses[i].linear()).normalized();
    if (i > 0 && q[i].dot(q[i - 1]) < 0.0) q[i].coeffs() = -q[i].coeffs();
  }
  // Control point i + 1 belongs to pose i; the outer two are extrapolated linearly (natural ends)
  // and held, and the inner ones are corrected until the curve passes through every pose. At a
  // knot the curve is (c_i + 4 c_{i+1} + c_{i+2}) / 6: a diagonally dominant system, so the
  // fixed-point iteration below converges by at least 2/3 per round, on SO(3) as in R^3.
  std::vector<Vector3> cp(n + 2);
  std::vector<Eigen::Quaterniond> cq(n + 2);
  for (std::size_t i = 0; i < n; ++i) {
    cp[i + 1] = p[i];
    cq[i + 1] = q[i];
  }
  const std::size_t a = n >= 2 ? 1 : 0;
  cp[0] = 2.0 * p[0] - p[a];
  cq[0] = q[0] * so3_exp(Vector3(-so3_log(Eigen::Quaterniond(q[0].conjugate() * q[a]))));
  cp[n + 1] = 2.0 * p[n - 1] - p[n - 1 - a];
  cq[n + 1] = q[n - 1] * so3_exp(Vector3(so3_log(Eigen::Quaterniond(q[n - 1 - a].conjugate() * q[n - 1]))));
  SplineTrajectory spline;
  double error = 0.0;
  for (int round = 0; round < 200; ++round) {
    spline = SplineTrajectory(t0, dt, cp, cq);
    error = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::Quaterniond qs;
      Vector3 ps;
      spline.pose(t0 + static_cast<double>(i) * dt, qs, ps);
      const Vector3 dp = p[i] - ps;
      const Vector3 dr = so3_log(Eigen::Quaterniond(qs.conjugate() * q[i]));
      error = std::max({error, dp.norm(), dr.norm()});
      cp[i + 1] += dp;
      cq[i + 1] = (cq[i + 1] * so3_exp(dr)).normalized();
    }
    if (error < 1e-10) break;
  }
  if (max_error != nullptr) *max_error = error;
  return SplineTrajectory(t0, dt, std::move(cp), std::move(cq));
}

}  // namespace tether::sim
