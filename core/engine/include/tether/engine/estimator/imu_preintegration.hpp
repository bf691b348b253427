// On-manifold IMU preintegration (Forster et al., "On-Manifold Preintegration for Real-Time
// Visual-Inertial Odometry", T-RO 2017), the measurement of the paper's IMU factor (Eqs. 4-7).
//
// Conventions (fixed here, used by imu_factor.hpp and imu_motion.hpp):
//  - Frames: the IMU frame is the body; states are T_world_imu and v_world (world, z up). Gravity
//    is a world vector, (0, 0, -9.80665) m/s^2 unless configured.
//  - Measurements: acc is the specific force in the IMU frame [m/s^2] (+9.81 on z when level and
//    at rest), gyro the angular rate in the IMU frame [rad/s]. The measured value is
//    true + bias + white noise.
//  - Time model between samples: nearest-sample hold. Sample k is held constant over its cell,
//    from the midpoint with the previous sample to the midpoint with the next one (the first
//    and last samples extend without bound), so a measurement stands for the time around its
//    stamp. [t_i, t_j] is cut at the cell boundaries; at t_i and t_j the sample whose cell
//    contains them is held (nothing is interpolated). Each held piece is one step of Eqs. (4)-(6)
//    with the acceleration rotated at the piece's middle (R_k Exp(omega dt / 2)). Together this
//    is second order in the sample period; a plain Euler step with the sample held until the
//    next one would lag the motion by half a period (first order).
//  - Errors and tangents: rotation errors are on the right, R_true = R_est * Exp(phi). A pose
//    perturbation is T * Exp([omega; v]) with lie.hpp's SE(3) exponential (to first order:
//    R * Exp(omega), p + R * v); velocity and bias perturbations are additive.
//  - Orders: the preintegrated covariance and the residual are 9-vectors [rotation (rad);
//    velocity (m/s); position (m)]. A bias is 6 numbers [acc (m/s^2); gyro (rad/s)], as in
//    factor_plugin.hpp.
//
// Threading: an ImuPreintegration is a value; const methods may be called concurrently.
#pragma once

#include <tether/status.hpp>
#include <tether/types.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cstddef>
#include <vector>

namespace tether {

using Vector9 = Eigen::Matrix<double, 9, 1>;
using Matrix9 = Eigen::Matrix<double, 9, 9>;

/// Standard gravity [m/s^2].
constexpr double kStandardGravity = 9.80665;

/// IMU noise as continuous-time densities (the numbers in an IMU's data sheet / Kalibr's imu.yaml).
struct ImuNoiseSettings {
  double acc_noise = 0.05;                ///< accelerometer white noise density [m/s^2/sqrt(Hz)]
  double gyro_noise = 0.005;              ///< gyro white noise density [rad/s/sqrt(Hz)]
  double acc_bias_random_walk = 0.001;    ///< accelerometer bias random walk [m/s^3/sqrt(Hz)]
  double gyro_bias_random_walk = 0.0001;  ///< gyro bias random walk [rad/s^2/sqrt(Hz)]
};

/// Settings of a preintegration.
struct ImuPreintegrationSettings {
  ImuNoiseSettings noise;                                        ///< white noise densities (bias walks unused here)
  Vector3 gravity_world = Vector3(0.0, 0.0, -kStandardGravity);  ///< gravity in the world frame [m/s^2]
};

/// Accelerometer and gyro biases (subtracted from the measurements).
struct ImuBias {
  Vector3 acc = Vector3::Zero();   ///< [m/s^2]
  Vector3 gyro = Vector3::Zero();  ///< [rad/s]

  /// [acc; gyro], the layout of the bias parameter block.
  Vector6 vector() const {
    Vector6 b;
    b << acc, gyro;
    return b;
  }
  static ImuBias from_vector(const Vector6& b) { return ImuBias{b.head<3>(), b.tail<3>()}; }
};

/// Pose and velocity of the IMU at one time.
struct NavState {
  Isometry3 T_world_imu = Isometry3::Identity();
  Vector3 v_world = Vector3::Zero();  ///< [m/s]
};

/// Jacobians of the 9-residual w.r.t. the tangent of each state block (see the header comment).
struct ImuResidualJacobians {
  Eigen::Matrix<double, 9, 6> d_pose_i;  ///< w.r.t. [omega; v] of T_world_imu(i)
  Eigen::Matrix<double, 9, 3> d_v_i;     ///< w.r.t. v_world(i)
  Eigen::Matrix<double, 9, 6> d_bias_i;  ///< w.r.t. [acc; gyro] bias at i
  Eigen::Matrix<double, 9, 6> d_pose_j;  ///< w.r.t. [omega; v] of T_world_imu(j)
  Eigen::Matrix<double, 9, 3> d_v_j;     ///< w.r.t. v_world(j)
};

/// The relative motion Delta R_ij, Delta v_ij, Delta p_ij between two frames, in the IMU frame
/// at i, independent of the states at i and j (gravity and v_i enter only in predict/residual).
/// Integrated with the bias `bias_hat`; a different bias is applied to first order through the
/// bias Jacobians (Forster Eq. 44), without re-integrating.
class ImuPreintegration {
 public:
  explicit ImuPreintegration(const ImuPreintegrationSettings& settings = {}, const ImuBias& bias_hat = {});

  /// Forgets every measurement and starts again at Delta = identity with `bias_hat`.
  void reset(const ImuBias& bias_hat);

  /// One step: `acc` [m/s^2] and `gyro` [rad/s] (raw, biases not removed) held for `dt` [s].
  /// Steps with dt <= 0 or non-finite input are ignored (and return false).
  bool integrate_measurement(const Vector3& acc, const Vector3& gyro, double dt);

  /// Integrates `samples` (stamps strictly increasing) over [t_i, t_j] with the nearest-sample
  /// hold of the header comment; samples outside the interval serve only as boundary holds.
  /// Appends to what was integrated before (call reset() for a new interval). Only the samples
  /// around [t_i, t_j] are looked at (binary search), so `samples` may be a long buffer.
  /// Errors (nothing is integrated): kInvalidArgument if t_j < t_i, a stamp does not increase or
  /// a value is not finite; kInsufficientData if there is no sample. An IMU gap is not an error:
  /// check longest_gap().
  Status integrate(const ImuSample* samples, std::size_t count, double t_i, double t_j);
  Status integrate(const std::vector<ImuSample>& samples, double t_i, double t_j) {
    return integrate(samples.data(), samples.size(), t_i, t_j);
  }

  /// Integrates the stored measurements again with a new linearization bias (exact, not first order).
  void reintegrate(const ImuBias& bias_hat);

  // The preintegrated measurement at bias_hat.
  double delta_t() const { return delta_t_; }          ///< [s] t_j - t_i
  const Matrix3& delta_R() const { return delta_R_; }  ///< R_i^T R_j
  const Vector3& delta_v() const { return delta_v_; }  ///< [m/s] in the IMU frame at i
  const Vector3& delta_p() const { return delta_p_; }  ///< [m] in the IMU frame at i
  const ImuBias& bias_hat() const { return bias_hat_; }
  /// Covariance of [delta_phi; delta_v; delta_p] from the white noise [rad^2, (m/s)^2, m^2],
  /// linearized at bias_hat; bias uncertainty is not in it (that is the random-walk factor's).
  const Matrix9& covariance() const { return covariance_; }
  /// Longest stretch of the integrated intervals without a sample [s], the stretches from t_i to
  /// the first sample and from the last one to t_j included (integrate() only; 0 before).
  double longest_gap() const { return longest_gap_; }
  /// Alias of longest_gap() (the name in the first draft of this API).
  double longest_hold() const { return longest_gap_; }
  std::size_t num_measurements() const { return measurements_.size(); }
  const ImuPreintegrationSettings& settings() const { return settings_; }

  // Bias Jacobians at bias_hat (Forster Appendix): d Delta / d bias.
  const Matrix3& d_R_d_bg() const { return d_R_d_bg_; }  ///< rotation tangent (right) per gyro bias
  const Matrix3& d_v_d_ba() const { return d_v_d_ba_; }
  const Matrix3& d_v_d_bg() const { return d_v_d_bg_; }
  const Matrix3& d_p_d_ba() const { return d_p_d_ba_; }
  const Matrix3& d_p_d_bg() const { return d_p_d_bg_; }

  // First-order bias correction: the measurement as if integrated with `bias`.
  Matrix3 corrected_delta_R(const ImuBias& bias) const;
  Vector3 corrected_delta_v(const ImuBias& bias) const;
  Vector3 corrected_delta_p(const ImuBias& bias) const;

  /// State at j from the state at i and the bias at i (bias-corrected to first order).
  NavState predict(const NavState& state_i, const ImuBias& bias_i) const;

  /// The residual of Eq. (7), [r_R; r_v; r_p]:
  ///   r_R = Log(dR^T R_i^T R_j)
  ///   r_v = R_i^T (v_j - v_i - g dt) - dv
  ///   r_p = R_i^T (p_j - p_i - v_i dt - 0.5 g dt^2) - dp
  /// with dR, dv, dp bias-corrected to `bias_i` (the paper writes r_v, r_p with the opposite sign;
  /// the cost is the same). Fills `jacobians` (tangents as in the header comment) when not null.
  Vector9 residual(const NavState& state_i, const ImuBias& bias_i, const NavState& state_j,
                   ImuResidualJacobians* jacobians = nullptr) const;

 private:
  struct Measurement {
    Vector3 acc;
    Vector3 gyro;
    double dt;
  };
  void step(const Measurement& m);

  ImuPreintegrationSettings settings_;
  ImuBias bias_hat_;
  double delta_t_ = 0.0;
  Matrix3 delta_R_ = Matrix3::Identity();
  Eigen::Quaterniond delta_q_ = Eigen::Quaterniond::Identity();  ///< the same rotation, kept normalized
  Vector3 delta_v_ = Vector3::Zero();
  Vector3 delta_p_ = Vector3::Zero();
  Matrix3 d_R_d_bg_ = Matrix3::Zero();
  Matrix3 d_v_d_ba_ = Matrix3::Zero();
  Matrix3 d_v_d_bg_ = Matrix3::Zero();
  Matrix3 d_p_d_ba_ = Matrix3::Zero();
  Matrix3 d_p_d_bg_ = Matrix3::Zero();
  Matrix9 covariance_ = Matrix9::Zero();
  double longest_gap_ = 0.0;
  std::vector<Measurement> measurements_;  ///< kept for reintegrate()
};

/// Index of the sample held at time t (the nearest one; at a midpoint, the later one).
/// Precondition: count > 0, stamps increasing.
inline std::size_t held_sample_index(const ImuSample* samples, std::size_t count, double t) {
  const ImuSample* after =
      std::upper_bound(samples, samples + count, t, [](double x, const ImuSample& s) { return x < s.stamp; });
  std::size_t n = static_cast<std::size_t>(after - samples);  // first stamp > t
  if (n == count) return count - 1;
  if (n > 0 && t < 0.5 * (samples[n - 1].stamp + samples[n].stamp)) --n;
  return n;
}

/// The nearest-sample hold of `samples` over [t_i, t_j]: calls `step(sample, dt)` for every held
/// piece, in time order (what integrate() steps through; tests integrate the same pieces). Returns false (and calls nothing) when
/// `count` is 0 or t_j < t_i. Stamps must increase.
template <typename StepFn>
bool for_each_held_interval(const ImuSample* samples, std::size_t count, double t_i, double t_j, StepFn&& step) {
  if (count == 0 || !(t_j >= t_i)) return false;
  double t = t_i;
  for (std::size_t n = held_sample_index(samples, count, t_i); n < count && t < t_j; ++n) {
    const double cell_end = n + 1 < count ? 0.5 * (samples[n].stamp + samples[n + 1].stamp) : t_j;
    const double end = std::min(cell_end, t_j);
    if (end > t) step(samples[n], end - t);
    t = std::max(t, end);
  }
  return true;
}

}  // namespace tether
