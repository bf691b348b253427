#include <tether/estimator/imu_motion.hpp>

#include <tether/lie.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

namespace tether {

namespace {

std::atomic<std::uint64_t> next_generation{1};

Status validate(const ImuSample* samples, std::size_t count, double begin, double end) {
  if (count == 0) return Status::error(Status::Code::kInsufficientData, "imu motion: no IMU sample");
  if (std::isnan(begin) || std::isnan(end) || begin > end) {
    return Status::error(Status::Code::kInvalidArgument, "imu motion: the span [begin, end] is empty or NaN");
  }
  for (std::size_t k = 0; k < count; ++k) {
    const ImuSample& s = samples[k];
    if (!std::isfinite(s.stamp) || !s.acc.allFinite() || !s.gyro.allFinite()) {
      return Status::error(Status::Code::kInvalidArgument, "imu motion: sample " + std::to_string(k) + " is not finite");
    }
    if (k > 0 && !(s.stamp > samples[k - 1].stamp)) {
      return Status::error(Status::Code::kInvalidArgument, "imu motion: sample " + std::to_string(k) + " stamp " +
                                                               std::to_string(s.stamp) + " does not increase");
    }
  }
  return Status::ok();
}

// The pose at the reference time of the last query on this thread.
struct ReferenceCache {
  std::uint64_t generation = 0;
  double reference = 0.0;
  Eigen::Quaterniond q_ref_anchor = Eigen::Quaterniond::Identity();
  Vector3 p_anchor_ref = Vector3::Zero();
};

}  // namespace

ImuMotionPrediction::ImuMotionPrediction(const ImuMotionSettings& settings) : settings_(settings) {}

void ImuMotionPrediction::clear() {
  nodes_.clear();
  stamps_.clear();
  has_state_ = false;
  anchor_node_ = 0;
  generation_ = next_generation.fetch_add(1);
}

Status ImuMotionPrediction::reset(const ImuSample* samples, std::size_t count, double state_stamp,
                                  const NavState& state, const ImuBias& bias, double begin, double end) {
  clear();
  if (!std::isfinite(state_stamp) || !state.T_world_imu.matrix().allFinite() || !state.v_world.allFinite() ||
      !bias.acc.allFinite() || !bias.gyro.allFinite()) {
    return Status::error(Status::Code::kInvalidArgument, "imu motion: the state estimate is not finite");
  }
  Status status = build(samples, count, state_stamp, &state, bias, begin, end);
  if (status.is_ok()) has_state_ = true;
  return status;
}

Status ImuMotionPrediction::reset_gyro_only(const ImuSample* samples, std::size_t count, const Vector3& gyro_bias,
                                            double begin, double end) {
  clear();
  if (!gyro_bias.allFinite()) return Status::error(Status::Code::kInvalidArgument, "imu motion: gyro bias is not finite");
  ImuBias bias;
  bias.gyro = gyro_bias;
  return build(samples, count, 0.0, nullptr, bias, begin, end);
}

Status ImuMotionPrediction::build(const ImuSample* samples, std::size_t count, double anchor_stamp,
                                  const NavState* anchor, const ImuBias& bias, double begin, double end) {
  if (Status s = validate(samples, count, begin, end); !s.is_ok()) return s;
  const double span_begin = anchor ? std::min(begin, anchor_stamp) : begin;
  const double span_end = anchor ? std::max(end, anchor_stamp) : end;

  // Samples lo..hi: from the last at or before the span's start to the first at or after its end.
  std::size_t lo = 0;
  while (lo + 1 < count && samples[lo + 1].stamp <= span_begin) ++lo;
  std::size_t hi = lo;
  while (hi + 1 < count && samples[hi].stamp < span_end) ++hi;
  first_sample_stamp_ = samples[lo].stamp;
  last_sample_stamp_ = samples[hi].stamp;
  if (anchor && (anchor_stamp < first_sample_stamp_ - settings_.max_extrapolation ||
                 anchor_stamp > last_sample_stamp_ + settings_.max_extrapolation)) {
    return Status::error(Status::Code::kInsufficientData,
                         "imu motion: the state stamp " + std::to_string(anchor_stamp) +
                             " is outside the IMU samples [" + std::to_string(first_sample_stamp_) + ", " +
                             std::to_string(last_sample_stamp_) + "] beyond the allowed extrapolation");
  }

  // Nodes at the sample stamps, plus one at the state stamp; each holds the sample at or before it
  // (the first sample for a node before every sample).
  std::vector<std::size_t> held;  // sample index held from each node
  nodes_.reserve(hi - lo + 2);
  held.reserve(hi - lo + 2);
  bool anchor_placed = anchor == nullptr;
  for (std::size_t k = lo; k <= hi; ++k) {
    if (!anchor_placed && anchor_stamp <= samples[k].stamp) {
      if (anchor_stamp < samples[k].stamp) {
        anchor_node_ = nodes_.size();
        nodes_.push_back(Node{anchor_stamp, {}, {}, {}, {}, {}, 0});
        held.push_back(k == 0 ? 0 : k - 1);
      } else {
        anchor_node_ = nodes_.size();  // on the sample's own node
      }
      anchor_placed = true;
    }
    nodes_.push_back(Node{samples[k].stamp, {}, {}, {}, {}, {}, 0});
    held.push_back(k);
  }
  if (!anchor_placed) {
    anchor_node_ = nodes_.size();
    nodes_.push_back(Node{anchor_stamp, {}, {}, {}, {}, {}, 0});
    held.push_back(hi);
  }

  // IMU gaps: a sample held longer than max_sample_gap before the next one.
  std::uint32_t gaps = 0;
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    nodes_[n].gaps = gaps;
    const std::size_t k = held[n];
    const bool holds_forward = nodes_[n].stamp >= samples[k].stamp;
    if (holds_forward && k + 1 < count && samples[k + 1].stamp - samples[k].stamp > settings_.max_sample_gap &&
        n + 1 < nodes_.size()) {
      ++gaps;
    }
  }

  const Vector3 g = anchor ? settings_.gravity_world : Vector3::Zero();
  auto held_values = [&](Node& node, std::size_t n) {
    const ImuSample& s = samples[held[n]];
    node.omega = s.gyro - bias.gyro;
    node.a_anchor = anchor ? Vector3(g + node.q * (s.acc - bias.acc)) : Vector3::Zero();
  };

  Node& a = nodes_[anchor_node_];
  if (anchor) {
    a.q = Eigen::Quaterniond(anchor->T_world_imu.linear()).normalized();
    a.p = anchor->T_world_imu.translation();
    a.v = anchor->v_world;
  } else {
    a.q.setIdentity();
    a.p.setZero();
    a.v.setZero();
  }
  held_values(a, anchor_node_);
  // Forwards from the anchor: one Euler step of Eqs. (4)-(6) per held interval.
  for (std::size_t n = anchor_node_; n + 1 < nodes_.size(); ++n) {
    const Node& from = nodes_[n];
    Node& to = nodes_[n + 1];
    const double dt = to.stamp - from.stamp;
    to.q = (from.q * so3_exp(Vector3(from.omega * dt))).normalized();
    to.v = from.v + from.a_anchor * dt;
    to.p = from.p + from.v * dt + 0.5 * from.a_anchor * dt * dt;
    held_values(to, n + 1);
  }
  // Backwards: the exact inverse of the same step.
  for (std::size_t n = anchor_node_; n-- > 0;) {
    const Node& next = nodes_[n + 1];
    Node& node = nodes_[n];
    const double dt = next.stamp - node.stamp;
    node.omega = samples[held[n]].gyro - bias.gyro;
    node.q = (next.q * so3_exp(Vector3(-node.omega * dt))).normalized();
    held_values(node, n);
    node.v = next.v - node.a_anchor * dt;
    node.p = next.p - node.v * dt - 0.5 * node.a_anchor * dt * dt;
  }

  stamps_.reserve(nodes_.size());
  for (const Node& n : nodes_) stamps_.push_back(n.stamp);
  return Status::ok();
}

double ImuMotionPrediction::covered_begin() const {
  return nodes_.empty() ? kUnbounded : first_sample_stamp_ - settings_.max_extrapolation;
}

double ImuMotionPrediction::covered_end() const {
  return nodes_.empty() ? -kUnbounded : last_sample_stamp_ + settings_.max_extrapolation;
}

bool ImuMotionPrediction::covered(double t) const {
  return !nodes_.empty() && t >= covered_begin() && t <= covered_end();
}

std::size_t ImuMotionPrediction::interval_of(double t) const {
  const auto it = std::upper_bound(stamps_.begin(), stamps_.end(), t);
  return it == stamps_.begin() ? 0 : static_cast<std::size_t>(it - stamps_.begin()) - 1;
}

bool ImuMotionPrediction::gap_free(std::size_t a, std::size_t b) const {
  if (a > b) std::swap(a, b);
  // Intervals a..b; the interval after the last node is extrapolation, never a gap.
  const std::size_t end = std::min(b + 1, nodes_.size() - 1);
  return nodes_[end].gaps == nodes_[a].gaps;
}

void ImuMotionPrediction::pose_from_node(const Node& n, double t, Eigen::Quaterniond& q, Vector3& p) const {
  const double tau = t - n.stamp;
  q = n.q * so3_exp(Vector3(n.omega * tau));
  p = n.p + (n.v + 0.5 * tau * n.a_anchor) * tau;
}

bool ImuMotionPrediction::relative_pose(double reference, double t, Isometry3& T_ref_t) const {
  if (!covered(reference) || !covered(t)) return false;
  const std::size_t k_ref = interval_of(reference);
  const std::size_t k_t = interval_of(t);
  if (!gap_free(k_ref, k_t)) return false;
  if (has_state_ && (!gap_free(anchor_node_, k_ref) || !gap_free(anchor_node_, k_t))) return false;

  thread_local ReferenceCache cache;
  if (cache.generation != generation_ || cache.reference != reference) {
    Eigen::Quaterniond q_anchor_ref;
    pose_from_node(nodes_[k_ref], reference, q_anchor_ref, cache.p_anchor_ref);
    cache.q_ref_anchor = q_anchor_ref.conjugate();
    cache.generation = generation_;
    cache.reference = reference;
  }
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
