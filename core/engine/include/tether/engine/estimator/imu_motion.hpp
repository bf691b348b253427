// Motion prediction from buffered IMU samples, for deskewing (preprocessor.hpp): the pose of the
// IMU at any time of a sweep relative to the IMU at a reference time.
//
// Two modes:
//  - full state (after initialization): from a state estimate (stamp, T_world_imu, v_world,
//    biases) the IMU is integrated forwards and backwards with gravity: rotation, velocity and
//    position.
//  - gyro only (before initialization): the gyro minus a gyro bias is integrated; the
//    translation of every relative pose is zero.
// The time model is the nearest-sample hold of imu_preintegration.hpp, and the table's steps
// are ImuPreintegration's, so a full-state prediction agrees with ImuPreintegration::predict to
// rounding at the cell boundaries. Inside a cell the acceleration is rotated at the cell's middle
// rather than at the partial step's: a difference of about |omega| |a| dt^2 in velocity and
// |omega| |a| dt^3 in position (1e-4 m/s and 3e-7 m at 200 Hz, 1 rad/s).
//
// Cost: reset() integrates the samples once into a table of states at the cell boundaries (call
// it once per sweep, with the sweep's time span). A query finds its cell (a guess from the mean
// spacing, then a short walk), evaluates one small-angle SO(3) exponential and a quadratic in
// time; the pose at the last reference time is cached per thread, so a sweep of points that
// share a reference costs one pose evaluation per point.
//
// Threading: reset() must not run concurrently with queries; queries (const) may run from any
// number of threads at once.
#pragma once

#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/preprocessor.hpp>
#include <tether/status.hpp>
#include <tether/types.hpp>

#include <Eigen/Geometry>

#include <cstdint>
#include <limits>
#include <vector>

namespace tether {

/// Settings of the motion prediction.
struct ImuMotionSettings {
  double max_extrapolation = 0.05;  ///< [s] a query may lie this far before the first / after the last table sample
  double max_sample_gap = 0.1;      ///< [s] a hold longer than this is an IMU gap: queries across it fail
  Vector3 gravity_world = Vector3(0.0, 0.0, -kStandardGravity);  ///< [m/s^2]
};

/// MotionPrediction from IMU samples (see the header comment).
class ImuMotionPrediction final : public MotionPrediction {
 public:
  static constexpr double kUnbounded = std::numeric_limits<double>::infinity();

  explicit ImuMotionPrediction(const ImuMotionSettings& settings = {});

  /// Full-state mode: the state (T_world_imu, v_world) at `state_stamp` [s] and the biases,
  /// integrated through `samples` (stamps strictly increasing). Only the samples needed to cover
  /// [begin, end] and the state stamp are integrated (all of them by default), so `samples` may
  /// be a long buffer. Queries are then covered from the cell of the sample nearest to
  /// min(begin, state_stamp) to that nearest to max(end, state_stamp), and at the ends of the
  /// buffer up to max_extrapolation beyond the first / last sample.
  /// Errors: kInvalidArgument (unsorted or non-finite samples, begin > end), kInsufficientData
  /// (no sample, or the state stamp is farther than max_extrapolation outside the samples).
  /// On error the prediction is empty: every query returns false.
  Status reset(const ImuSample* samples, std::size_t count, double state_stamp, const NavState& state, const ImuBias& bias,
               double begin = -kUnbounded, double end = kUnbounded);
  Status reset(const std::vector<ImuSample>& samples, double state_stamp, const NavState& state, const ImuBias& bias,
               double begin = -kUnbounded, double end = kUnbounded) {
    return reset(samples.data(), samples.size(), state_stamp, state, bias, begin, end);
  }

  /// Gyro-only mode: rotation from gyro - gyro_bias [rad/s], zero translation. Errors as reset().
  Status reset_gyro_only(const ImuSample* samples, std::size_t count, const Vector3& gyro_bias = Vector3::Zero(),
                         double begin = -kUnbounded, double end = kUnbounded);
  Status reset_gyro_only(const std::vector<ImuSample>& samples, const Vector3& gyro_bias = Vector3::Zero(),
                         double begin = -kUnbounded, double end = kUnbounded) {
    return reset_gyro_only(samples.data(), samples.size(), gyro_bias, begin, end);
  }

  /// Empties the prediction (queries return false).
  void clear();

  /// T_imu(reference)_imu(t). False when either time is outside [covered_begin(), covered_end()]
  /// or an IMU gap lies between them (or, in full-state mode, between them and the state stamp).
  bool relative_pose(double reference, double t, Isometry3& T_ref_t) const override;
  bool has_state() const override { return has_state_; }

  /// Full-state mode: the predicted T_world_imu and v_world at `t`. False in gyro-only mode and
  /// where relative_pose would fail.
  bool state_at(double t, NavState& state) const;

  /// The span that queries may use [s] (empty when begin > end, e.g. after clear()).
  double covered_begin() const;
  double covered_end() const;

 private:
  struct Node {
    double stamp;          ///< [s]
    Eigen::Quaterniond q;  ///< anchor <- imu (world in full-state mode)
    Vector3 p;             ///< [m] in the anchor frame
    Vector3 v;             ///< [m/s] in the anchor frame
    Vector3 omega;         ///< bias-corrected rate held from this node [rad/s], IMU frame
    Vector3 a_anchor;      ///< acceleration held from this node (gravity included) [m/s^2], anchor frame
    std::uint32_t gaps;    ///< IMU gaps among the intervals before this node
  };

  // anchor == nullptr: gyro-only, the anchor is the first node.
  Status build(const ImuSample* samples, std::size_t count, double anchor_stamp, const NavState* anchor, const ImuBias& bias,
               double begin, double end);
  std::size_t interval_of(double t) const;
  bool covered(double t) const;
  void pose_from_node(const Node& n, double t, Eigen::Quaterniond& q, Vector3& p) const;
  bool gap_free(std::size_t a, std::size_t b) const;

  ImuMotionSettings settings_;
  bool has_state_ = false;
  std::vector<Node> nodes_;
  std::vector<double> stamps_;    ///< nodes_[i].stamp, for the binary search
  double covered_begin_ = 0.0;    ///< [s]
  double covered_end_ = 0.0;      ///< [s]
  std::uint32_t total_gaps_ = 0;  ///< gap pieces, the last node's included
  double inverse_spacing_ = 0.0;  ///< nodes per second, for the first guess of a search [1/s]
  std::size_t anchor_node_ = 0;
  std::uint64_t generation_ = 0;  ///< unique per reset, keys the per-thread reference cache
};

}  // namespace tether
