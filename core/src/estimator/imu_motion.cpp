#include <tether/engine/estimator/imu_motion.hpp>

#include <tether/lie.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

namespace tether {

namespace {

std::atomic<std::uint64_t> next_generation{1};

Status validate(const ImuSample* samples, std::size_t lo, std::size_t hi) {
  for (std::size_t k = lo; k <= hi; ++k) {
    const ImuSample& s = samples[k];
    if (!std::isfinite(s.stamp) || !s.acc.allFinite() || !s.gyro.allFinite()) {
      return Status::error(Status::Code::kInvalidArgument, "imu motion: sample " + std::to_string(k) + " is not finite");
    }
    if (k > lo && !(s.stamp > samples[k - 1].stamp)) {
      return Status::error(Status::Code::kInvalidArgument, "imu motion: sample " + std::to_string(k) + " stamp " +
                                                               std::to_string(s.stamp) + " does not increase");
    }
  }
  return Status::ok();
}

double midpoint(const ImuSample* samples, std::size_t k) { return 0.5 * (samples[k - 1].stamp + samples[k].stamp); }

// Exp for the small rotations inside one held piece (a query's omega * tau): fourth-order
// series, error below theta^6 / 46080 (2e-11 at 0.1 rad), without sqrt/sin/cos.
Eigen::Quaterniond small_rotation_exp(const Vector3& phi) {
  const double t2 = phi.squaredNorm();
  if (t2 > 0.01) return so3_exp(phi);
  const double real = 1.0 - t2 / 8.0 + t2 * t2 / 384.0;
  const double imag = 0.5 - t2 / 48.0 + t2 * t2 / 3840.0;
  return Eigen::Quaterniond(real, imag * phi.x(), imag * phi.y(), imag * phi.z());
}

// The pose at the reference time of the last query on this thread.
struct ReferenceCache {
  std::uint64_t generation = 0;
  double reference = 0.0;
  Eigen::Quaterniond q_ref_anchor = Eigen::Quaterniond::Identity();
  Vector3 p_anchor_ref = Vector3::Zero();
  std::size_t interval = 0;
};

}  // namespace

ImuMotionPrediction::ImuMotionPrediction(const ImuMotionSettings& settings) : settings_(settings) {}

void ImuMotionPrediction::clear() {
  nodes_.clear();
  stamps_.clear();
  has_state_ = false;
  anchor_node_ = 0;
  total_gaps_ = 0;
  inverse_spacing_ = 0.0;
  generation_ = next_generation.fetch_add(1);
}

Status ImuMotionPrediction::reset(const ImuSample* samples, std::size_t count, double state_stamp, const NavState& state,
                                  const ImuBias& bias, double begin, double end) {
  clear();
  if (!std::isfinite(state_stamp) || !state.T_world_imu.matrix().allFinite() || !state.v_world.allFinite() ||
      !bias.acc.allFinite() || !bias.gyro.allFinite()) {
    return Status::error(Status::Code::kInvalidArgument, "imu motion: the state estimate is not finite");
  }
  Status status = build(samples, count, state_stamp, &state, bias, begin, end);
  if (status.is_ok()) has_state_ = true;
  return status;
}

Status ImuMotionPrediction::reset_gyro_only(const ImuSample* samples, std::size_t count, const Vector3& gyro_bias, double begin,
                                            double end) {
  clear();
  if (!gyro_bias.allFinite()) return Status::error(Status::Code::kInvalidArgument, "imu motion: gyro bias is not finite");
  ImuBias bias;
  bias.gyro = gyro_bias;
  return build(samples, count, 0.0, nullptr, bias, begin, end);
}

Status ImuMotionPrediction::build(const ImuSample* samples, std::size_t count, double anchor_stamp, const NavState* anchor,
                                  const ImuBias& bias, double begin, double end) {
  if (count == 0) return Status::error(Status::Code::kInsufficientData, "imu motion: no IMU sample");
  if (std::isnan(begin) || std::isnan(end) || begin > end) {
    return Status::error(Status::Code::kInvalidArgument, "imu motion: the span [begin, end] is empty or NaN");
  }
  const double span_begin = anchor ? std::min(begin, anchor_stamp) : begin;
  const double span_end = anchor ? std::max(end, anchor_stamp) : end;
  // Cells lo..hi (nearest-sample hold) cover the span; one more sample on each side bounds them.
  const std::size_t lo = held_sample_index(samples, count, span_begin);
  const std::size_t hi = std::max(lo, held_sample_index(samples, count, span_end));
  if (Status s = validate(samples, lo == 0 ? 0 : lo - 1, std::min(hi + 1, count - 1)); !s.is_ok()) return s;
  if (anchor && (anchor_stamp < samples[0].stamp - settings_.max_extrapolation ||
                 anchor_stamp > samples[count - 1].stamp + settings_.max_extrapolation)) {
    return Status::error(Status::Code::kInsufficientData, "imu motion: the state stamp " + std::to_string(anchor_stamp) +
                                                              " is outside the IMU samples [" + std::to_string(samples[0].stamp) +
                                                              ", " + std::to_string(samples[count - 1].stamp) +
                                                              "] beyond the allowed extrapolation");
  }
  covered_begin_ = lo == 0 ? samples[0].stamp - settings_.max_extrapolation : midpoint(samples, lo);
  covered_end_ = hi + 1 == count ? samples[count - 1].stamp + settings_.max_extrapolation : midpoint(samples, hi + 1);

  // Nodes: the cell boundaries inside the span and the anchor (the state stamp, or the first
  // sample in gyro-only mode); each holds the sample of the cell it starts in.
  if (!anchor) anchor_stamp = samples[lo].stamp;
  std::vector<std::size_t> held;
  nodes_.reserve(hi - lo + 2);
  held.reserve(hi - lo + 2);
  auto add_node = [&](double stamp, std::size_t k) {
    nodes_.push_back(
        Node{stamp, Eigen::Quaterniond::Identity(), Vector3::Zero(), Vector3::Zero(), Vector3::Zero(), Vector3::Zero(), 0});
    held.push_back(k);
  };
  bool anchor_placed = false;
  for (std::size_t k = lo + 1; k <= hi; ++k) {
    const double boundary = midpoint(samples, k);
    if (!anchor_placed && anchor_stamp <= boundary) {
      anchor_node_ = nodes_.size();
      if (anchor_stamp < boundary) add_node(anchor_stamp, k - 1);
      anchor_placed = true;
    }
    add_node(boundary, k);
  }
  if (!anchor_placed) {
    anchor_node_ = nodes_.size();
    add_node(anchor_stamp, hi);
  }

  // IMU gaps: a node's piece that reaches into the stretch between two samples farther apart
  // than max_sample_gap.
  std::uint32_t gaps = 0;
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    nodes_[n].gaps = gaps;
    const std::size_t k = held[n];
    const double start = n == 0 ? std::min(nodes_[n].stamp, covered_begin_) : nodes_[n].stamp;
    const double stop = n + 1 < nodes_.size() ? nodes_[n + 1].stamp : covered_end_;
    const bool gap_after =
        k + 1 < count && samples[k + 1].stamp - samples[k].stamp > settings_.max_sample_gap && stop > samples[k].stamp;
    const bool gap_before =
        k > 0 && samples[k].stamp - samples[k - 1].stamp > settings_.max_sample_gap && start < samples[k].stamp;
    if (gap_after || gap_before) ++gaps;
  }
  total_gaps_ = gaps;

  const Vector3 g = anchor ? settings_.gravity_world : Vector3::Zero();
  // The node's held rate and its acceleration in the anchor frame, rotated at the middle of its
  // piece (as ImuPreintegration does); the last piece ends at covered_end().
  auto held_values = [&](std::size_t n) {
    Node& node = nodes_[n];
    const ImuSample& s = samples[held[n]];
    node.omega = s.gyro - bias.gyro;
    const double dt = n + 1 < nodes_.size() ? nodes_[n + 1].stamp - node.stamp : std::max(0.0, covered_end_ - node.stamp);
    node.a_anchor =
        anchor ? Vector3(g + node.q * (so3_exp(Vector3(node.omega * (0.5 * dt))) * (s.acc - bias.acc))) : Vector3::Zero();
  };

  Node& a = nodes_[anchor_node_];
  if (anchor) {
    a.q = Eigen::Quaterniond(anchor->T_world_imu.linear()).normalized();
    a.p = anchor->T_world_imu.translation();
    a.v = anchor->v_world;
  }
  held_values(anchor_node_);
  // Forwards from the anchor: one step of Eqs. (4)-(6) per held piece.
  for (std::size_t n = anchor_node_; n + 1 < nodes_.size(); ++n) {
    const Node& from = nodes_[n];
    Node& to = nodes_[n + 1];
    const double dt = to.stamp - from.stamp;
    to.q = (from.q * so3_exp(Vector3(from.omega * dt))).normalized();
    to.v = from.v + from.a_anchor * dt;
    to.p = from.p + from.v * dt + 0.5 * from.a_anchor * dt * dt;
    held_values(n + 1);
  }
  // Backwards: the exact inverse of the same step.
  for (std::size_t n = anchor_node_; n-- > 0;) {
    const Node& next = nodes_[n + 1];
    Node& node = nodes_[n];
    const double dt = next.stamp - node.stamp;
    node.q = (next.q * so3_exp(Vector3(-(samples[held[n]].gyro - bias.gyro) * dt))).normalized();
    held_values(n);
    node.v = next.v - node.a_anchor * dt;
    node.p = next.p - node.v * dt - 0.5 * node.a_anchor * dt * dt;
  }

  stamps_.reserve(nodes_.size());
  for (const Node& n : nodes_) stamps_.push_back(n.stamp);
  inverse_spacing_ = nodes_.size() > 1 ? (nodes_.size() - 1) / (stamps_.back() - stamps_.front()) : 0.0;
  return Status::ok();
}

double ImuMotionPrediction::covered_begin() const { return nodes_.empty() ? kUnbounded : covered_begin_; }

double ImuMotionPrediction::covered_end() const { return nodes_.empty() ? -kUnbounded : covered_end_; }

// The query helpers are `inline` so that the compiler may inline them despite -fPIC.
inline bool ImuMotionPrediction::covered(double t) const { return !nodes_.empty() && t >= covered_begin_ && t <= covered_end_; }

inline std::size_t ImuMotionPrediction::interval_of(double t) const {
  // IMU stamps are nearly uniform: guess from the mean node spacing, then walk a few nodes.
  const std::size_t n = stamps_.size();
  const double guess = (t - stamps_[0]) * inverse_spacing_;
  std::size_t k = guess <= 0.0 ? 0 : std::min(n - 1, static_cast<std::size_t>(guess));
  for (int steps = 0; steps < 4; ++steps) {
    if (stamps_[k] > t) {
      if (k == 0) return 0;
      --k;
    } else if (k + 1 < n && stamps_[k + 1] <= t) {
      ++k;
    } else {
      return k;
    }
  }
  const auto it = std::upper_bound(stamps_.begin(), stamps_.end(), t);
  return it == stamps_.begin() ? 0 : static_cast<std::size_t>(it - stamps_.begin()) - 1;
}

inline bool ImuMotionPrediction::gap_free(std::size_t a, std::size_t b) const {
  if (total_gaps_ == 0) return true;
  if (a > b) std::swap(a, b);
  // Pieces a..b: gaps[n] counts the gap pieces before node n; the last piece has its own flag.
  const std::size_t last = nodes_.size() - 1;
  const std::uint32_t through_b = b < last ? nodes_[b + 1].gaps : total_gaps_;
  return through_b == nodes_[a].gaps;
}

inline void ImuMotionPrediction::pose_from_node(const Node& n, double t, Eigen::Quaterniond& q, Vector3& p) const {
  const double tau = t - n.stamp;
  q = n.q * small_rotation_exp(n.omega * tau);
  p = n.p + (n.v + 0.5 * tau * n.a_anchor) * tau;
}

bool ImuMotionPrediction::relative_pose(double reference, double t, Isometry3& T_ref_t) const {
  if (!covered(reference) || !covered(t)) return false;
  thread_local ReferenceCache cache;
  if (cache.generation != generation_ || cache.reference != reference) {
    const std::size_t k_ref = interval_of(reference);
    Eigen::Quaterniond q_anchor_ref;
    pose_from_node(nodes_[k_ref], reference, q_anchor_ref, cache.p_anchor_ref);
    cache.q_ref_anchor = q_anchor_ref.conjugate();
    cache.interval = k_ref;
    cache.generation = generation_;
    cache.reference = reference;
  }
  const std::size_t k_ref = cache.interval;
  const std::size_t k_t = interval_of(t);
  if (!gap_free(k_ref, k_t)) return false;
  if (has_state_ && (!gap_free(anchor_node_, k_ref) || !gap_free(anchor_node_, k_t))) return false;
  Eigen::Quaterniond q_anchor_t;
  Vector3 p_anchor_t;
  pose_from_node(nodes_[k_t], t, q_anchor_t, p_anchor_t);
  T_ref_t.linear() = (cache.q_ref_anchor * q_anchor_t).toRotationMatrix();
  if (has_state_) {
    T_ref_t.translation() = cache.q_ref_anchor * (p_anchor_t - cache.p_anchor_ref);
  } else {
    T_ref_t.translation().setZero();
  }
  T_ref_t.makeAffine();
  return true;
}

bool ImuMotionPrediction::state_at(double t, NavState& state) const {
  if (!has_state_ || !covered(t)) return false;
  const std::size_t k = interval_of(t);
  if (!gap_free(anchor_node_, k)) return false;
  const Node& n = nodes_[k];
  Eigen::Quaterniond q;
  Vector3 p;
  pose_from_node(n, t, q, p);
  state.T_world_imu.setIdentity();
  state.T_world_imu.linear() = q.normalized().toRotationMatrix();
  state.T_world_imu.translation() = p;
  state.v_world = n.v + n.a_anchor * (t - n.stamp);
  return true;
}

}  // namespace tether
