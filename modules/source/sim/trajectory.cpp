// Scripted routes: waypoint following with speed, turn-rate and acceleration limits, then the
// overlays that make a hand-held sensor (sway, quick-motion swings, violent shaking).
#include "rng.hpp"
#include "simulator.hpp"

#include <tether/lie.hpp>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tether::sim {

namespace {

double wrap_angle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// 0 outside [start, end], 1 inside, with C1 ramps so that the spline stays well-behaved.
double envelope(double t, double start, double end) {
  const double ramp = std::min(1.0, 0.25 * (end - start));
  return smoothstep((t - start) / ramp) * smoothstep((end - t) / ramp);
}

struct RouteSample {
  Eigen::Vector2d p;
  double yaw;
  double height;
  double speed;
};

const ChallengeSpec* active(const std::vector<ChallengeSpec>& challenges, const std::string& type, double t) {
  for (const ChallengeSpec& c : challenges)
    if (c.type == type && t >= c.start && t < c.end) return &c;
  return nullptr;
}

std::vector<RouteSample> simulate_route(const Scenario& s, double dt, double& route_duration) {
  const TrajectorySettings& tr = s.trajectory;
  std::vector<RouteSample> out;
  Eigen::Vector2d p = tr.start_xy, v = Eigen::Vector2d::Zero();
  double yaw = tr.start_yaw, yaw_rate = 0.0, height = tr.height, t = 0.0;
  auto record = [&]() { out.push_back({p, yaw, height, v.norm()}); };
  record();
  const long idle = std::lround(tr.idle_start / dt);
  for (long i = 0; i < idle; ++i) {
    t += dt;
    record();
  }

  auto turn_towards = [&](double desired, double turn_rate) {
    const double e = wrap_angle(desired - yaw);
    const double cmd = std::clamp(2.0 * e, -turn_rate, turn_rate);
    yaw_rate += std::clamp(cmd - yaw_rate, -tr.yaw_accel * dt, tr.yaw_accel * dt);
    yaw += yaw_rate * dt;
    return e;
  };
  auto accelerate = [&](const Eigen::Vector2d& v_cmd, double accel) {
    Eigen::Vector2d dv = v_cmd - v;
    const double max_dv = accel * dt;
    if (dv.norm() > max_dv) dv *= max_dv / dv.norm();
    v += dv;
    p += v * dt;
  };

  Eigen::Vector2d prev_xy = tr.start_xy;
  double prev_height = tr.height;
  const long max_steps = std::lround(3600.0 / dt);
  for (std::size_t w = 0; w < tr.waypoints.size(); ++w) {
    const WaypointSpec& wp = tr.waypoints[w];
    const bool last = w + 1 == tr.waypoints.size();
    const bool stop_here = last || wp.wait > 0.0;
    // Slow down for sharp corners.
    double corner = 1.0;
    if (!last) {
      const Eigen::Vector2d a = wp.xy - prev_xy, b = tr.waypoints[w + 1].xy - wp.xy;
      if (a.norm() > 1e-6 && b.norm() > 1e-6) corner = std::clamp(0.25 + 0.75 * a.normalized().dot(b.normalized()), 0.25, 1.0);
    }
    const double seg_len = std::max(1e-6, (wp.xy - prev_xy).norm());
    const double target_height = wp.height.value_or(prev_height);
    const double accel = wp.accel.value_or(tr.accel);
    long steps = 0;
    while (true) {
      const ChallengeSpec* quick = active(s.challenges, "quick_motion", t);
      const double speed = quick != nullptr ? quick->speed : wp.speed.value_or(tr.speed);
      const double turn_rate = quick != nullptr ? std::max(quick->turn_rate, 0.05) : wp.turn_rate.value_or(tr.turn_rate);
      const double reach = std::clamp(0.5 * speed, 0.3, 1.5);
      const Eigen::Vector2d to = wp.xy - p;
      const double dist = to.norm();
      const double desired = wp.yaw ? *wp.yaw : (dist > 0.2 ? std::atan2(to.y(), to.x()) : yaw);
      const double e = turn_towards(desired, turn_rate);
      // Facing the way: turn on the spot first when the target is behind.
      const double facing = wp.yaw ? 1.0 : std::clamp((std::cos(e) - 0.5) / 0.5, 0.0, 1.0);
      const double v_end = stop_here ? 0.0 : speed * corner;
      const double brake = std::sqrt(v_end * v_end + 1.6 * accel * std::max(dist - (stop_here ? 0.0 : reach), 0.0));
      const double v_target = std::min(speed * facing, brake);
      accelerate(dist > 1e-9 ? Eigen::Vector2d(v_target * to / dist) : Eigen::Vector2d::Zero(), accel);
      height = prev_height + (target_height - prev_height) * std::clamp(1.0 - dist / seg_len, 0.0, 1.0);
      t += dt;
      record();
      const bool reached = stop_here ? (dist < 0.05 && v.norm() < 0.05) : dist < reach;
      if (reached) break;
      if (++steps > max_steps) {
        throw std::runtime_error("trajectory.waypoints[" + std::to_string(w) + "]: not reached within an hour of simulated time");
      }
    }
    // Waiting: come to rest and keep turning towards the held heading.
    const long wait = std::lround(wp.wait / dt);
    for (long i = 0; i < wait; ++i) {
      if (wp.yaw)
        turn_towards(*wp.yaw, wp.turn_rate.value_or(tr.turn_rate));
      else
        turn_towards(yaw, tr.turn_rate);
      accelerate(Eigen::Vector2d::Zero(), accel);
      t += dt;
      record();
    }
    spdlog::debug("sim: waypoint {} reached at {:.1f} s", w, t);
    prev_xy = wp.xy;
    prev_height = target_height;
  }
  for (long guard = 0; (v.norm() > 1e-3 || std::abs(yaw_rate) > 1e-3) && guard < 100000; ++guard) {
    turn_towards(yaw, tr.turn_rate);
    accelerate(Eigen::Vector2d::Zero(), tr.accel);
    t += dt;
    record();
  }
  const long idle_end = std::lround(tr.idle_end / dt);
  for (long i = 0; i < idle_end; ++i) {
    t += dt;
    record();
  }
  route_duration = t;
  return out;
}

// A smooth random signal: a sum of sines with random frequencies and phases, unit amplitude sum.
struct Wobble {
  double f[3], phase[3], a[3];
  void init(Rng& rng, double f_lo, double f_hi) {
    double sum = 0.0;
    for (int i = 0; i < 3; ++i) {
      f[i] = rng.uniform(f_lo, f_hi);
      phase[i] = rng.uniform(0.0, 2.0 * M_PI);
      a[i] = rng.uniform(0.5, 1.0);
      sum += a[i];
    }
    for (double& ai : a) ai /= sum;
  }
  double operator()(double t) const {
    double v = 0.0;
    for (int i = 0; i < 3; ++i) v += a[i] * std::sin(2.0 * M_PI * f[i] * t + phase[i]);
    return v;
  }
};

// The file's pose at `stamp` (linear in position, slerp in rotation between its neighbours).
Isometry3 interpolate(const std::vector<ReferencePose>& poses, double stamp) {
  auto after = std::lower_bound(poses.begin(), poses.end(), stamp, [](const ReferencePose& p, double t) { return p.stamp < t; });
  if (after == poses.begin()) return poses.front().T_world_imu;
  if (after == poses.end()) return poses.back().T_world_imu;
  const ReferencePose& b = *after;
  const ReferencePose& a = *(after - 1);
  const double w = (stamp - a.stamp) / (b.stamp - a.stamp);
  const Eigen::Quaterniond qa(a.T_world_imu.linear()), qb(b.T_world_imu.linear());
  Isometry3 T = Isometry3::Identity();
  T.linear() = qa.slerp(w, qb).normalized().toRotationMatrix();
  T.translation() = (1.0 - w) * a.T_world_imu.translation() + w * b.T_world_imu.translation();
  return T;
}

// Mean specific force of the recorded IMU in the file's frame, over [t_begin, t_end] (file clock):
// at rest or averaged over a walk it is gravity's reaction, so it should point along +z.
Vector3 mean_specific_force(const std::vector<ReferencePose>& poses, const std::vector<ImuSample>& imu, double t_begin,
                            double t_end) {
  Vector3 sum = Vector3::Zero();
  for (const ImuSample& sample : imu) {
    if (sample.stamp < t_begin || sample.stamp > t_end) continue;
    sum += interpolate(poses, sample.stamp).linear() * sample.acc;
  }
  return sum;
}

// A recorded trajectory, placed: the interpolating spline through the file's poses on their own
// (median) spacing, so that pose(t) returns the file's poses at its stamps, and velocity,
// acceleration and body rate come from the same C2 curve for a simulated IMU.
SplineTrajectory recorded_trajectory(const Scenario& s, double& route_duration) {
  const RecordedTrajectory& r = s.trajectory.recorded;
  const std::vector<ReferencePose>& poses = r.poses;
  const double t_first = poses.front().stamp, t_last = poses.back().stamp;
  const double t_zero = t_first + r.start;  // file stamp of the scenario's time 0
  const double t_end = r.duration > 0.0 ? t_zero + r.duration : t_last;

  Eigen::Matrix3d R_level = Eigen::Matrix3d::Identity();
  if (!s.imu.recorded.empty()) {
    const Vector3 f = mean_specific_force(poses, s.imu.recorded, t_zero, t_end);
    if (f.norm() > 0.0) {
      const double tilt = std::acos(std::clamp(f.normalized().z(), -1.0, 1.0)) * 180.0 / M_PI;
      spdlog::info("sim: the recorded IMU's mean specific force is {:.2f} deg off the trajectory file's +z{}", tilt,
                   r.level ? "; levelled" : "");
      if (!r.level && tilt > 2.0)
        spdlog::warn("sim: {}: the trajectory's frame is not level; set trajectory.level: true", r.file);
      if (r.level) R_level = Eigen::Quaterniond::FromTwoVectors(f, Vector3::UnitZ()).toRotationMatrix();
    }
  }
  Isometry3 T_world_file = Isometry3::Identity();
  T_world_file.linear() = Eigen::AngleAxisd(r.yaw, Vector3::UnitZ()).toRotationMatrix() * R_level;
  T_world_file.translation() = r.offset;

  std::vector<double> gaps(poses.size() - 1);
  for (std::size_t i = 1; i < poses.size(); ++i) gaps[i - 1] = poses[i].stamp - poses[i - 1].stamp;
  std::nth_element(gaps.begin(), gaps.begin() + static_cast<long>(gaps.size() / 2), gaps.end());
  const double dt = gaps[gaps.size() / 2];
  // Knots on the file's own spacing from its first stamp, so that a uniform file is hit exactly;
  // a ragged one is resampled there first.
  const std::size_t n = static_cast<std::size_t>(std::floor((t_last - t_first) / dt + 1e-6)) + 1;
  std::vector<Isometry3> knots(n);
  for (std::size_t i = 0; i < n; ++i) knots[i] = T_world_file * interpolate(poses, t_first + static_cast<double>(i) * dt);
  double error = 0.0;
  SplineTrajectory spline = interpolating_spline(t_first - t_zero, dt, knots, &error);
  spdlog::debug("sim: {} poses from {}, knot spacing {:.4f} s, fit residual {:.1e}", n, r.file, dt, error);
  // The last sweep and IMU samples need the pose a little past the data.
  const double margin = r.duration > 0.0 ? 0.0 : 0.2;
  route_duration = std::max(0.0, std::min(t_end, spline.end_time() + t_zero) - t_zero - margin);
  return spline;
}

}  // namespace

SplineTrajectory make_trajectory(const Scenario& s, const World& world, double& route_duration) {
  if (!s.trajectory.recorded.file.empty()) return recorded_trajectory(s, route_duration);
  const TrajectorySettings& tr = s.trajectory;
  const double dt = tr.knot_dt;
  std::vector<RouteSample> route = simulate_route(s, dt, route_duration);
  const double duration = s.duration > 0.0 ? s.duration : route_duration;
  // Knot k belongs to time (k - 1) dt; cover the data plus a margin for the last sweep and IMU.
  const std::size_t num_knots = static_cast<std::size_t>(std::ceil((duration + 1.0) / dt)) + 3;

  Rng rng(hash_key(s.seed, static_cast<std::uint64_t>(Stream::kTrajectory)));
  Wobble roll, pitch, yaw_w, bob_z, side;
  roll.init(rng, 0.1, 0.7);
  pitch.init(rng, 0.1, 0.7);
  yaw_w.init(rng, 0.05, 0.5);
  bob_z.init(rng, 0.1, 0.6);
  side.init(rng, 0.1, 0.5);
  // Shaking: six sinusoids about random axes, each contributing the same angular rate.
  struct Shake {
    Vector3 axis;
    double f, phase;
  };
  std::vector<Shake> shakes(6);
  for (Shake& sh : shakes) {
    sh.axis = Vector3(rng.normal(), rng.normal(), rng.normal()).normalized();
    sh.f = rng.uniform(1.5, 3.5);
    sh.phase = rng.uniform(0.0, 2.0 * M_PI);
  }

  // Ground height along the route, smoothed over +-0.25 s so that cell edges of the height field
  // do not show up as acceleration spikes.
  std::vector<double> ground(route.size());
  for (std::size_t i = 0; i < route.size(); ++i) ground[i] = world.ground_height(route[i].p.x(), route[i].p.y());
  const long half = std::max(1L, std::lround(0.25 / dt));
  std::vector<double> ground_smooth(route.size());
  for (std::size_t i = 0; i < route.size(); ++i) {
    double sum = 0.0;
    int n = 0;
    for (long j = -half; j <= half; ++j) {
      const long idx = std::clamp(static_cast<long>(i) + j, 0L, static_cast<long>(route.size()) - 1);
      sum += ground[static_cast<std::size_t>(idx)];
      ++n;
    }
    ground_smooth[i] = sum / n;
  }

  const double sway = tr.sway;
  std::vector<Vector3> positions(num_knots);
  std::vector<Eigen::Quaterniond> rotations(num_knots);
  for (std::size_t k = 0; k < num_knots; ++k) {
    const double t = (static_cast<double>(k) - 1.0) * dt;
    const std::size_t idx = std::min(route.size() - 1, k == 0 ? 0 : k - 1);
    const RouteSample& r = route[idx];
    const double moving = std::min(1.0, r.speed / 0.8);
    double d_roll = sway * (1.2 * M_PI / 180.0) * roll(t);
    double d_pitch = sway * (1.5 * M_PI / 180.0) * pitch(t);
    double d_yaw = sway * (2.0 * M_PI / 180.0) * yaw_w(t);
    double dz = sway * (0.01 * bob_z(t) + 0.012 * moving * std::sin(2.0 * M_PI * 1.8 * t));
    double lateral = sway * 0.02 * side(t);
    for (const ChallengeSpec& c : s.challenges) {
      if (c.type != "quick_motion") continue;
      const double env = envelope(t, c.start, c.end);
      if (env <= 0.0) continue;
      // Swings whose combined peak rate is about the challenge's turn rate.
      const double a = 0.8 * c.turn_rate / (2.0 * M_PI * 0.3);
      d_yaw += env * a * std::sin(2.0 * M_PI * 0.3 * (t - c.start));
      d_pitch += env * 0.3 * a * std::sin(2.0 * M_PI * 0.45 * (t - c.start) + 1.0);
      d_roll += env * 0.2 * a * std::sin(2.0 * M_PI * 0.55 * (t - c.start) + 2.0);
      lateral += env * 0.25 * std::sin(2.0 * M_PI * 0.4 * (t - c.start));
      dz += env * 0.12 * std::sin(2.0 * M_PI * 0.5 * (t - c.start) + 0.5);
    }
    Vector3 shake = Vector3::Zero();
    Vector3 shake_xyz = Vector3::Zero();
    for (const ChallengeSpec& c : s.challenges) {
      if (c.type != "shaking") continue;
      const double env = envelope(t, c.start, c.end);
      if (env <= 0.0) continue;
      const double per_term = c.rate / std::sqrt(0.5 * static_cast<double>(shakes.size()));
      for (const Shake& sh : shakes) {
        const double amp = per_term / (2.0 * M_PI * sh.f);
        shake += env * amp * std::sin(2.0 * M_PI * sh.f * t + sh.phase) * sh.axis;
        shake_xyz += env * 0.03 * std::sin(2.0 * M_PI * sh.f * 0.7 * t + 2.0 * sh.phase) * sh.axis;
      }
    }
    const double yaw = r.yaw + d_yaw;
    const Eigen::Vector2d side_dir(-std::sin(r.yaw), std::cos(r.yaw));
    const Eigen::Vector2d xy = r.p + lateral * side_dir;
    positions[k] = Vector3(xy.x(), xy.y(), ground_smooth[idx] + r.height + dz) + shake_xyz;
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Vector3::UnitZ())) *
                                 Eigen::Quaterniond(Eigen::AngleAxisd(d_pitch, Vector3::UnitY())) *
                                 Eigen::Quaterniond(Eigen::AngleAxisd(d_roll, Vector3::UnitX())) * so3_exp(shake);
    rotations[k] = q.normalized();
  }
  return SplineTrajectory(0.0, dt, std::move(positions), std::move(rotations));
}

}  // namespace tether::sim
