// Gravity direction and IMU-state estimation: LiDAR-only odometry over a short window, then a
// batch of relative-pose and preintegrated IMU factors (paper Eqs. 10-12).
#include <ceres/autodiff_cost_function.h>
#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <string>
#include <tether/engine/estimator/gravity_init.hpp>
#include <tether/engine/estimator/imu_factor.hpp>
#include <tether/factor/se3_manifold.hpp>
#include <tether/lie.hpp>
#include <utility>

#include "gravity_init_terms.hpp"

namespace tether {

namespace {

using gravity_init_terms::BiasPrior;
using gravity_init_terms::GaugePrior;
using gravity_init_terms::GyroPath;
using gravity_init_terms::RelativePoseError;
using gravity_init_terms::UpDirectionPrior;

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) { return std::chrono::duration<double, std::milli>(Clock::now() - start).count(); }

std::string format_message(const char* format, double a, double b = 0.0, double c = 0.0) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), format, a, b, c);
  return buffer;
}

double yaw_of(const Matrix3& R) {
  const double x = R(0, 0), y = R(1, 0);
  return std::hypot(x, y) < 1e-9 ? 0.0 : std::atan2(y, x);  // pitch at +-90 deg: yaw undefined, 0
}

double angle_deg(const Vector3& a, const Vector3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI; }

}  // namespace

Result<double> detect_accelerometer_scale(const std::vector<ImuSample>& samples, double gravity, double tolerance) {
  if (samples.empty()) return Status::error(Status::Code::kInsufficientData, "accelerometer units: no IMU samples");
  double sum = 0.0;
  for (const ImuSample& s : samples) {
    if (!s.acc.allFinite()) {
      return Status::error(Status::Code::kInvalidArgument,
                           format_message("accelerometer units: a sample at t = %.6f s is not finite", s.stamp));
    }
    sum += s.acc.norm();
  }
  const double mean = sum / static_cast<double>(samples.size());
  if (std::abs(mean / gravity - 1.0) <= tolerance) return 1.0;
  if (std::abs(mean - 1.0) <= tolerance) return gravity;
  return Status::error(Status::Code::kInvalidArgument,
                       format_message("accelerometer units: the mean |acc| is %.4g, which fits neither m/s^2 (about %.4g) nor g "
                                      "(about 1); set the scale explicitly",
                                      mean, gravity));
}

Matrix3 rotation_aligning(const Vector3& mu_in, const Vector3& g_in) {
  const Vector3 g = g_in.normalized();
  Vector3 mu = mu_in.normalized();
  Matrix3 R_flip = Matrix3::Identity();
  if (1.0 + mu.dot(g) < 1e-3) {
    // (Nearly) antiparallel, a sensor upside down: Eq. (11) tends to 0/0. Turn by pi about an
    // axis normal to g first; what is left is a small rotation.
    Vector3 axis = g.cross(Vector3::UnitX());
    if (axis.norm() < 1e-3) axis = g.cross(Vector3::UnitY());
    R_flip = Eigen::AngleAxisd(M_PI, axis.normalized()).toRotationMatrix();
    mu = R_flip * mu;
  }
  const Vector3 psi = mu.cross(g);  // Eq. (10)
  const double c = mu.dot(g);
  // Eq. (11) with (1 - c) / |psi|^2 = 1 / (1 + c), which stays accurate near c = -1.
  const Matrix3 W = skew(psi);
  const Matrix3 R = (Matrix3::Identity() + W + W * W / (1.0 + c)) * R_flip;
  return Eigen::Quaterniond(R).normalized().toRotationMatrix();
}

struct GravityInitializer::Impl {
  struct Frame {
    double stamp = 0.0;
    PointCloud cloud;   ///< until registered
    double span = 0.0;  ///< [s] largest per-point time
    bool registered = false;
    bool degenerate = false;  ///< the registration Hessian was (nearly) singular
    Isometry3 T_odom_imu = Isometry3::Identity();
    double register_ms = 0.0;
  };

  Impl(const GravityInitSettings& s, const RegistrationBackend& b) : settings(s), backend(b) {}

  GravityInitSettings settings;
  const RegistrationBackend& backend;
  std::deque<Frame> frames;
  std::vector<ImuSample> imu;  ///< raw, increasing stamps
  std::shared_ptr<IncrementalTarget> target;
  std::size_t skipped_imu = 0;
  std::size_t restarts = 0;
  Se3Manifold manifold;

  void restart() {
    frames.clear();
    target.reset();
    ++restarts;
  }

  bool imu_covers(double t0, double t1) const { return !imu.empty() && imu.front().stamp <= t0 && imu.back().stamp >= t1; }

  // Registers frames waiting for IMU, in order; `force` also those the IMU does not reach yet.
  Status process_pending(bool force) {
    while (true) {
      auto it = std::find_if(frames.begin(), frames.end(), [](const Frame& f) { return !f.registered; });
      if (it == frames.end()) return Status::ok();
      const bool covered = !imu.empty() && imu.back().stamp >= it->stamp + it->span;
      const bool stale = frames.back().stamp - it->stamp > 0.5;  // no IMU arrives: do not wait forever
      if (!covered && !stale && !force) return Status::ok();
      if (Status status = register_frame(*it); !status) return status;
    }
  }

  // The frame's points in the IMU frame at its stamp: the rotation within the sweep from the
  // gyro, the translation from `v_imu` (IMU frame at the stamp) held over the sweep.
  PointCloud deskewed(const Frame& frame, const Vector3& v_imu) const {
    PointCloud cloud = frame.cloud;
    if (!settings.deskew || !cloud.has_times() || !(frame.span > 0.0)) return cloud;
    const GyroPath gyro(imu, frame.stamp, frame.stamp + frame.span);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const double tau = cloud.times[i];
      if (tau == 0.0) continue;
      cloud.points[i] = (gyro.at(frame.stamp + tau) * cloud.points[i].cast<double>() + v_imu * tau).cast<float>();
    }
    return cloud;
  }

  bool degenerate(const Matrix6& H) const {
    const auto ratio = [](const Matrix3& M) {
      const Eigen::SelfAdjointEigenSolver<Matrix3> e(0.5 * (M + M.transpose()));
      return e.eigenvalues()(2) > 0.0 ? e.eigenvalues()(0) / e.eigenvalues()(2) : 0.0;
    };
    return std::min(ratio(H.topLeftCorner<3, 3>()), ratio(H.bottomRightCorner<3, 3>())) < settings.degenerate_ratio;
  }

  bool deskews(const Frame& frame) const { return settings.deskew && frame.cloud.has_times() && frame.span > 0.0; }

  // Scan-to-model registration of `frame` from a constant-velocity prediction (the motion prior).
  Status register_frame(Frame& frame) {
    const auto start = Clock::now();
    Frame* last = nullptr;
    Frame* previous = nullptr;
    for (auto it = frames.rbegin(); it != frames.rend(); ++it) {
      if (!it->registered) continue;
      if (last == nullptr) {
        last = &*it;
      } else {
        previous = &*it;
        break;
      }
    }
    if (last == nullptr || !target) {
      // The first frame: the odometry frame. Its points stay raw until a velocity is known.
      auto created = backend.create_incremental_target();
      if (!created) return created.status();
      target = *created;
      auto source = backend.build_source(deskewed(frame, Vector3::Zero()));
      if (!source) return restart_from(frame, "building the source model: " + source.status().message(), false);
      if (Status status = target->insert(**source, Isometry3::Identity()); !status)
        return restart_from(frame, status.message(), false);
      frame.T_odom_imu = Isometry3::Identity();
      frame.registered = true;
      frame.register_ms = ms_since(start);
      return Status::ok();
    }

    // The last pose moved on with the last velocity; the rotation from the gyro when it covers
    // the interval, else the last angular velocity.
    const double dt = frame.stamp - last->stamp;
    Vector3 v_world = Vector3::Zero();
    Matrix3 dR = Matrix3::Identity();
    if (previous != nullptr) {
      const double dt_prev = last->stamp - previous->stamp;
      v_world = (last->T_odom_imu.translation() - previous->T_odom_imu.translation()) / dt_prev;
      const Isometry3 step = previous->T_odom_imu.inverse() * last->T_odom_imu;
      dR = so3_exp(Vector3(so3_log(Matrix3(step.linear())) * (dt / dt_prev))).toRotationMatrix();
    }
    if (imu_covers(last->stamp, frame.stamp)) dR = GyroPath(imu, last->stamp, frame.stamp).at(frame.stamp).toRotationMatrix();
    Isometry3 T = last->T_odom_imu;
    T.linear() = last->T_odom_imu.linear() * dR;
    T.translation() += v_world * dt;

    std::shared_ptr<const SourceModel> source;
    // Twice at most: once with the predicted velocity, once more with the one just registered
    // when the two would deskew the sweep differently by more than 5 mm. With the second frame,
    // the first is deskewed again too and the target rebuilt (it had no velocity).
    for (int pass = 0; pass < 2; ++pass) {
      auto built = backend.build_source(deskewed(frame, T.linear().transpose() * v_world));
      if (!built) return restart_from(frame, "building the source model: " + built.status().message(), false);
      source = *built;
      auto aligned = backend.align(*target, *source, T, settings.align);
      if (!aligned) return restart_from(frame, "registration: " + aligned.status().message(), true);
      const RegistrationTerms& terms = aligned->terms;
      const double inliers = terms.num_points ? static_cast<double>(terms.inliers) / static_cast<double>(terms.num_points) : 0.0;
      if (inliers < settings.min_inlier_fraction) {
        return restart_from(frame,
                            format_message("registration kept %.0f%% inliers (minimum %.0f%%)", 100.0 * inliers,
                                           100.0 * settings.min_inlier_fraction),
                            true);
      }
      T = aligned->T_target_source;
      frame.degenerate = degenerate(terms.hessian);
      const Vector3 v_registered = (T.translation() - last->T_odom_imu.translation()) / dt;
      if (pass == 1 || !deskews(frame) || (v_registered - v_world).norm() * frame.span < 0.005) break;
      v_world = v_registered;
      if (previous == nullptr && deskews(*last)) {
        // The first frame is the odometry frame: v_world is its IMU-frame velocity too.
        auto first = backend.build_source(deskewed(*last, v_world));
        auto created = backend.create_incremental_target();
        if (!first || !created) return restart_from(frame, "rebuilding the first frame", false);
        target = *created;
        if (Status status = target->insert(**first, Isometry3::Identity()); !status)
          return restart_from(frame, status.message(), false);
      }
    }
    if (Status status = target->insert(*source, T); !status) return restart_from(frame, status.message(), false);
    target->evict_older_than(static_cast<std::uint64_t>(std::max(1, settings.target_frames)));
    frame.T_odom_imu = T;
    frame.registered = true;
    frame.cloud = PointCloud();
    last->cloud = PointCloud();
    frame.register_ms = ms_since(start);
    return Status::ok();
  }

  // The odometry failed on `frame`: drop everything before it and, when `retry` (the frame itself
  // is usable, only its registration failed), start again from it.
  Status restart_from(Frame& frame, const std::string& reason, bool retry) {
    const double stamp = frame.stamp;
    Frame kept = std::move(frame);
    restart();
    const Status status = Status::error(Status::Code::kDegenerate, format_message("gravity init: frame at t = %.6f s: ", stamp) +
                                                                       reason + "; the window restarts");
    if (retry) {
      kept.registered = false;
      frames.push_back(std::move(kept));
      const Status again = register_frame(frames.back());
      if (!again) frames.clear();
    }
    return status;
  }

  // Half the mean frame interval: how far a window may fall short of `window` and still count
  // as covering it. Stamps are not exact multiples of the frame period (clock jitter, rounding of
  // large absolute stamps): with a fixed microsecond tolerance a 2 s window of 21 frames at 10 Hz
  // came out at 20 frames over 1.9 s or 21 frames just short of 2 s, and was ready only when the
  // rounding happened to favour it (6 s late on outdoor_02).
  double slack() const {
    if (frames.size() < 2) return 1e-6;
    return 0.5 * (frames.back().stamp - frames.front().stamp) / static_cast<double>(frames.size() - 1);
  }

  void trim() {
    if (frames.empty()) return;
    const double oldest = frames.back().stamp - settings.window - slack();
    while (frames.size() > 1 && frames.front().registered && frames.front().stamp < oldest) frames.pop_front();
    const double keep_from = frames.front().stamp - 0.5;
    const auto first =
        std::lower_bound(imu.begin(), imu.end(), keep_from, [](const ImuSample& s, double t) { return s.stamp < t; });
    if (first != imu.begin() && first - imu.begin() > 1) imu.erase(imu.begin(), first - 1);
  }

  std::string not_ready_reason() const {
    if (frames.empty()) return "gravity init: no frames yet";
    const double span = frames.back().stamp - frames.front().stamp;
    const int min_frames = std::max(2, settings.min_frames);
    if (static_cast<int>(frames.size()) < min_frames || span < settings.window - slack()) {
      return format_message("gravity init: %.0f frames over %.3f s, the window needs %.3f s", static_cast<double>(frames.size()),
                            span, settings.window) +
             format_message(" and %.0f frames", min_frames);
    }
    if (imu.empty()) return "gravity init: no IMU samples";
    if (imu.back().stamp < frames.back().stamp) {
      return format_message("gravity init: the IMU ends at t = %.6f s, before the last frame at t = %.6f s", imu.back().stamp,
                            frames.back().stamp);
    }
    return "";
  }

  /// `given`: the last frame's gravity direction (unit, IMU frame) and its sigma [rad], or null.
  Result<GravityInitResult> estimate(const std::pair<Vector3, double>* given);
};

Result<GravityInitResult> GravityInitializer::Impl::estimate(const std::pair<Vector3, double>* given) {
  if (Status status = process_pending(true); !status) return status;
  trim();
  if (const std::string reason = not_ready_reason(); !reason.empty())
    return Status::error(Status::Code::kInsufficientData, reason);
  const auto start = Clock::now();
  const std::size_t n = frames.size();
  const double t_first = frames.front().stamp, t_last = frames.back().stamp;
  if (imu.front().stamp > t_first + settings.max_imu_gap) {
    return Status::error(
        Status::Code::kInsufficientData,
        format_message("gravity init: the IMU starts at t = %.6f s, after the window's first frame at t = %.6f s",
                       imu.front().stamp, t_first));
  }

  // Accelerometer units from the window's samples.
  std::vector<ImuSample> samples;
  for (const ImuSample& s : imu)
    if (s.stamp >= t_first - 0.1 && s.stamp <= t_last + 0.1) samples.push_back(s);
  double acc_scale = settings.acc_scale;
  if (!(acc_scale > 0.0)) {
    auto detected = detect_accelerometer_scale(samples, settings.gravity);
    if (!detected) return detected.status();
    acc_scale = *detected;
  }
  for (ImuSample& s : samples) s.acc *= acc_scale;

  // Preintegration between consecutive frames.
  ImuPreintegrationSettings preintegration_settings;
  preintegration_settings.noise = settings.imu;
  preintegration_settings.gravity_world = Vector3(0.0, 0.0, -settings.gravity);
  std::vector<ImuPreintegration> preintegrations(n - 1, ImuPreintegration(preintegration_settings));
  double max_gap = 0.0;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    Status status = preintegrations[k].integrate(samples, frames[k].stamp, frames[k + 1].stamp);
    if (!status) return Status::error(status.code(), "gravity init: " + status.message());
    max_gap = std::max(max_gap, preintegrations[k].longest_gap());
    if (preintegrations[k].longest_gap() > settings.max_imu_gap) {
      return Status::error(Status::Code::kInsufficientData,
                           format_message("gravity init: an IMU gap of %.3f s between the frames at t = %.6f and %.6f s",
                                          preintegrations[k].longest_gap(), frames[k].stamp, frames[k + 1].stamp));
    }
  }

  // Eq. (11): the first rotation from the mean specific force, every sample rotated into the first
  // frame by the odometry (the sensor may turn during the window).
  const Isometry3 T_odom_first_inv = frames.front().T_odom_imu.inverse();
  Vector3 mean_acc = Vector3::Zero();
  std::size_t frame_index = 0;
  for (const ImuSample& s : samples) {
    if (s.stamp < t_first || s.stamp > t_last) continue;
    while (frame_index + 1 < n && frames[frame_index + 1].stamp <= s.stamp) ++frame_index;
    mean_acc += (T_odom_first_inv.linear() * frames[frame_index].T_odom_imu.linear()) * s.acc;
  }
  if (!(mean_acc.norm() > 1e-6)) {
    return Status::error(Status::Code::kDegenerate, "gravity init: the mean acceleration is zero (free fall?)");
  }
  const Matrix3 R_world_first = rotation_aligning(mean_acc.normalized());  // Eqs. (10)-(11)
  Isometry3 T_world_odom = Isometry3::Identity();
  T_world_odom.linear() = R_world_first;
  T_world_odom = T_world_odom * T_odom_first_inv;

  // States: pose and velocity per frame, one bias.
  std::vector<std::array<double, 7>> poses(n);
  std::vector<std::array<double, 3>> velocities(n);
  std::array<double, 6> bias{};
  std::vector<Isometry3> T_world(n);
  for (std::size_t k = 0; k < n; ++k) {
    T_world[k] = T_world_odom * frames[k].T_odom_imu;
    pose_to_block(T_world[k], poses[k].data());
  }
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t a = k == 0 ? 0 : k - 1, b = k + 1 == n ? n - 1 : k + 1;
    const Vector3 v = (T_world[b].translation() - T_world[a].translation()) / (frames[b].stamp - frames[a].stamp);
    std::copy(v.data(), v.data() + 3, velocities[k].data());
  }

  GravityInitResult result;
  result.acc_scale = acc_scale;
  result.max_imu_gap = max_gap;
  result.frames = n;
  double imu_sq = 0.0, rp_sq = 0.0;
  for (int round = 0; round < 2; ++round) {
    if (round == 1) {
      const ImuBias b = ImuBias::from_vector(Eigen::Map<const Vector6>(bias.data()));
      for (ImuPreintegration& p : preintegrations) p.reintegrate(b);
    }
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    for (std::size_t k = 0; k < n; ++k) {
      problem.AddParameterBlock(poses[k].data(), 7, &manifold);
      problem.AddParameterBlock(velocities[k].data(), 3);
    }
    problem.AddParameterBlock(bias.data(), 6);

    std::vector<ceres::ResidualBlockId> imu_blocks, rp_blocks;
    const Isometry3 T0 = T_world.front();
    const Eigen::Quaterniond q0(T0.linear());
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<GaugePrior, 4, 7>(new GaugePrior{
            q0.conjugate(), T0.translation(), T0.linear().transpose() * Vector3::UnitZ(), 1.0 / settings.gauge_sigma}),
        nullptr, poses[0].data());
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BiasPrior, 6, 6>(
                                 new BiasPrior{1.0 / settings.acc_bias_sigma, 1.0 / settings.gyro_bias_sigma}),
                             nullptr, bias.data());
    if (given != nullptr) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<UpDirectionPrior, 3, 7>(new UpDirectionPrior{-given->first, 1.0 / given->second}),
          nullptr, poses.back().data());
    }
    for (std::size_t k = 0; k + 1 < n; ++k) {
      const Isometry3 T_meas = frames[k].T_odom_imu.inverse() * frames[k + 1].T_odom_imu;
      rp_blocks.push_back(
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RelativePoseError, 6, 7, 7>(new RelativePoseError{
                                       Eigen::Quaterniond(T_meas.linear()).conjugate(), T_meas.translation(),
                                       1.0 / settings.relative_rotation_sigma, 1.0 / settings.relative_translation_sigma}),
                                   nullptr, poses[k].data(), poses[k + 1].data()));
      imu_blocks.push_back(problem.AddResidualBlock(new ImuFactor(preintegrations[k]), nullptr, poses[k].data(),
                                                    velocities[k].data(), bias.data(), poses[k + 1].data(),
                                                    velocities[k + 1].data()));
    }

    ceres::Solver::Options options;
    options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;  // a chain of frames: banded; dense took 3 s on 100 frames
    options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    options.max_num_iterations = settings.max_iterations;
    options.num_threads = std::max(1, settings.num_threads);
    options.function_tolerance = 1e-12;
    options.gradient_tolerance = 1e-14;
    options.parameter_tolerance = 1e-12;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      return Status::error(Status::Code::kInternal, "gravity init: the solver failed: " + summary.message);
    }
    result.iterations += static_cast<int>(summary.iterations.size()) - 1;

    if (round == 1) {
      const auto block_sq = [&problem](ceres::ResidualBlockId id) {
        double cost = 0.0;
        problem.EvaluateResidualBlock(id, false, &cost, nullptr, nullptr);
        return 2.0 * cost;
      };
      for (ceres::ResidualBlockId id : imu_blocks) imu_sq += block_sq(id);
      for (ceres::ResidualBlockId id : rp_blocks) rp_sq += block_sq(id);
    }
  }
  const double pairs = static_cast<double>(n - 1);
  result.imu_residual_rms = std::sqrt(imu_sq / (9.0 * pairs));
  result.relative_pose_residual_rms = std::sqrt(rp_sq / (6.0 * pairs));
  if (result.relative_pose_residual_rms > settings.max_relative_pose_rms) {
    return Status::error(Status::Code::kDegenerate,
                         format_message("gravity init: the odometry and the IMU disagree (relative-pose residual RMS %.2f, "
                                        "maximum %.2f): the registration may have slipped",
                                        result.relative_pose_residual_rms, settings.max_relative_pose_rms));
  }

  // The output frame: gravity-aligned, at the last frame's position, yaw 0 there.
  const Isometry3 T_first = pose_from_block(poses.front().data());
  const Isometry3 T_last = pose_from_block(poses.back().data());
  result.gravity_correction_deg =
      angle_deg(R_world_first.transpose() * Vector3::UnitZ(), T_first.linear().transpose() * Vector3::UnitZ());
  Isometry3 T_out_world = Isometry3::Identity();
  T_out_world.linear() = Eigen::AngleAxisd(-yaw_of(T_last.linear()), Vector3::UnitZ()).toRotationMatrix();
  T_out_world.translation() = -(T_out_world.linear() * T_last.translation());
  result.trajectory.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    Isometry3 T = T_out_world * pose_from_block(poses[k].data());
    T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
    result.trajectory.push_back(ReferencePose{frames[k].stamp, T});
    result.odometry.push_back(ReferencePose{frames[k].stamp, frames[k].T_odom_imu});
  }
  result.stamp = t_last;
  result.T_world_imu = result.trajectory.back().T_world_imu;
  result.T_world_imu.translation().setZero();
  result.v_world = T_out_world.linear() * Eigen::Map<const Vector3>(velocities.back().data());
  result.bias = ImuBias::from_vector(Eigen::Map<const Vector6>(bias.data()));
  result.gravity_imu = result.T_world_imu.linear().transpose() * Vector3(0.0, 0.0, -1.0);
  for (const Frame& f : frames) {
    result.odometry_ms += f.register_ms;
    result.degenerate_frames += f.degenerate ? 1 : 0;
  }
  result.optimization_ms = ms_since(start);
  return result;
}

GravityInitializer::GravityInitializer(const GravityInitSettings& settings, const RegistrationBackend& backend)
    : impl_(std::make_unique<Impl>(settings, backend)) {}

GravityInitializer::~GravityInitializer() = default;

void GravityInitializer::add_imu(const ImuSample& sample) {
  if (!sample.acc.allFinite() || !sample.gyro.allFinite() || !std::isfinite(sample.stamp) ||
      (!impl_->imu.empty() && sample.stamp <= impl_->imu.back().stamp)) {
    ++impl_->skipped_imu;
    return;
  }
  impl_->imu.push_back(sample);
}

Status GravityInitializer::add_frame(const PointCloud& cloud) {
  Impl& m = *impl_;
  if (!m.frames.empty() && !(cloud.stamp > m.frames.back().stamp)) {
    return Status::error(Status::Code::kInvalidArgument,
                         format_message("gravity init: frame at t = %.6f s is not after the previous one (t = %.6f s)",
                                        cloud.stamp, m.frames.back().stamp));
  }
  if (cloud.size() < static_cast<std::size_t>(std::max(1, m.settings.min_points))) {
    m.restart();
    return Status::error(
        Status::Code::kInsufficientData,
        format_message("gravity init: frame at t = %.6f s has %.0f points (minimum %.0f); the window restarts", cloud.stamp,
                       static_cast<double>(cloud.size()), static_cast<double>(m.settings.min_points)));
  }
  Impl::Frame frame;
  frame.stamp = cloud.stamp;
  frame.cloud = cloud;
  if (cloud.has_times() && cloud.times.size() == cloud.size()) {
    for (float t : cloud.times) frame.span = std::max(frame.span, static_cast<double>(t));
  } else {
    frame.cloud.times.clear();
  }
  m.frames.push_back(std::move(frame));
  const Status status = m.process_pending(false);
  m.trim();
  return status;
}

bool GravityInitializer::ready() const { return impl_->not_ready_reason().empty(); }
std::string GravityInitializer::not_ready_reason() const { return impl_->not_ready_reason(); }

Result<GravityInitResult> GravityInitializer::estimate() { return impl_->estimate(nullptr); }

Result<GravityInitResult> GravityInitializer::estimate_given_gravity(const Vector3& gravity_imu, double sigma) {
  if (!gravity_imu.allFinite() || !(gravity_imu.norm() > 1e-6) || !(sigma > 0.0) || !std::isfinite(sigma)) {
    return Status::error(Status::Code::kInvalidArgument,
                         "gravity init: the given gravity direction needs a finite non-zero vector and a sigma > 0");
  }
  const std::pair<Vector3, double> given(gravity_imu.normalized(), sigma);
  return impl_->estimate(&given);
}

void GravityInitializer::reset() {
  impl_->frames.clear();
  impl_->target.reset();
  impl_->imu.clear();
}

std::size_t GravityInitializer::num_frames() const { return impl_->frames.size(); }
std::size_t GravityInitializer::skipped_imu() const { return impl_->skipped_imu; }
std::size_t GravityInitializer::odometry_restarts() const { return impl_->restarts; }
const GravityInitSettings& GravityInitializer::settings() const { return impl_->settings; }

}  // namespace tether
