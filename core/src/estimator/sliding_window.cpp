// The sliding-window estimator: frames, factors, optimization, marginalization.
#include <tether/engine/estimator/estimator.hpp>
#include <tether/engine/estimator/imu_factor.hpp>
#include <tether/engine/estimator/marginalization.hpp>
#include <tether/factor/se3_manifold.hpp>
#include <tether/lie.hpp>
#include <tether/log.hpp>

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>

#include "integrity.hpp"
#include "window_frame.hpp"
#include "window_problem.hpp"

namespace tether {

using window::bias_ref;
using window::Factor;
using window::FactorType;
using window::Frame;
using window::pose_ref;
using window::vel_ref;

const char* to_string(EstimatorMode mode) {
  switch (mode) {
    case EstimatorMode::kTight: return "tight";
    case EstimatorMode::kOdometry: return "odometry";
    case EstimatorMode::kDecoupled: return "decoupled";
  }
  return "?";
}

struct Estimator::Impl : public FactorWindow {
  Impl(const EstimatorSettings& s, const RegistrationBackend& b, std::shared_ptr<const TargetModel> m)
      : settings(s), backend(b), map(std::move(m)) {
    preintegration_settings.noise = settings.imu;
    preintegration_settings.gravity_world = Vector3(0.0, 0.0, -settings.gravity);
    if (settings.mode == EstimatorMode::kOdometry) map.reset();
    if (settings.mode == EstimatorMode::kDecoupled) settings.scan_to_scan = 0;
  }

  EstimatorSettings settings;
  const RegistrationBackend& backend;
  std::shared_ptr<const TargetModel> map;
  ImuPreintegrationSettings preintegration_settings;
  Se3Manifold manifold;

  std::deque<std::unique_ptr<Frame>> frames;
  std::vector<Factor> factors;
  std::vector<ImuSample> imu;
  std::vector<std::pair<std::string, std::shared_ptr<FactorPlugin>>> plugins;

  bool has_initial = false;
  InitialState initial;
  std::optional<Matrix6> newest_covariance;  ///< of the newest pose after its solve (null: unknown)
  double covariance_ms = 0.0;                ///< of the newest frame
  RegistrationInformation information;       ///< what the newest frame's registration factors kept
  double map_inlier_share = 0.0;             ///< of the newest frame's scan-to-map factor (0: none)
  IntegrityMonitor integrity{settings};      ///< lost is latched there: only a restart (a new estimator) clears it
  double last_gap = 0.0;                     ///< [s] the newest frame interval without IMU (0: none)
  EstimatorStats stats;
  std::size_t evaluations_of_removed = 0;
  double last_imu_warning = -1e300;

  // ---- FactorWindow, for plugins
  std::size_t num_frames() const override { return frames.size(); }
  WindowFrame frame(std::size_t i) const override {
    const Frame& f = *frames.at(i);
    WindowFrame w;
    w.index = f.index;
    w.stamp = f.stamp;
    w.T_world_imu = f.T();
    w.v_world = f.v();
    w.bias = f.b();
    return w;
  }
  bool add_residual(ceres::CostFunction* cost, ceres::LossFunction* loss, const std::vector<StateRef>& states) override {
    std::shared_ptr<ceres::CostFunction> owned_cost(cost);
    std::shared_ptr<ceres::LossFunction> owned_loss(loss);
    if (cost == nullptr || states.size() != cost->parameter_block_sizes().size()) return false;
    Factor f;
    f.type = FactorType::kPlugin;
    f.record.cost = owned_cost;
    f.record.loss = owned_loss;
    for (std::size_t k = 0; k < states.size(); ++k) {
      if (states[k].frame >= frames.size()) return false;
      Frame& fr = *frames[states[k].frame];
      const BlockRef ref = states[k].block == StateBlock::kPose       ? pose_ref(fr)
                           : states[k].block == StateBlock::kVelocity ? vel_ref(fr)
                                                                      : bias_ref(fr);
      if (cost->parameter_block_sizes()[k] != ref.size) return false;
      f.record.blocks.push_back(ref);
    }
    factors.push_back(std::move(f));
    return true;
  }

  // ---- IMU
  void add_imu(const ImuSample& s) {
    if (!std::isfinite(s.stamp) || !s.acc.allFinite() || !s.gyro.allFinite()) {
      ++stats.skipped_imu;
      spdlog::warn("IMU sample at {:.6f} has non-finite values; skipped", s.stamp);
      return;
    }
    if (!imu.empty() && s.stamp <= imu.back().stamp) {
      ++stats.skipped_imu;
      if (s.stamp - last_imu_warning > 1.0 || s.stamp < last_imu_warning) {
        spdlog::warn("IMU sample at {:.6f} is not after the previous one ({:.6f}); skipped (further ones are counted)", s.stamp,
                     imu.back().stamp);
        last_imu_warning = s.stamp;
      }
      return;
    }
    imu.push_back(s);
  }

  // Samples relevant to [t_i, t_j]: from the last one at or before t_i.
  std::pair<const ImuSample*, std::size_t> imu_span(double t_i, double t_j) const {
    auto first = std::upper_bound(imu.begin(), imu.end(), t_i, [](double t, const ImuSample& s) { return t < s.stamp; });
    if (first != imu.begin()) --first;
    auto last = std::upper_bound(imu.begin(), imu.end(), t_j, [](double t, const ImuSample& s) { return t < s.stamp; });
    if (last != imu.end()) ++last;  // the nearest-sample hold at t_j may use the sample just after it
    return {imu.empty() ? nullptr : &*first, static_cast<std::size_t>(last - first)};
  }

  void prune_imu() {
    if (frames.empty() || imu.size() < 2048) return;
    const double keep_from = frames.back()->stamp - 1.0;
    auto it = std::lower_bound(imu.begin(), imu.end(), keep_from, [](const ImuSample& s, double t) { return s.stamp < t; });
    if (it - imu.begin() > 1024) imu.erase(imu.begin(), it - 1);
  }

  // ---- factors
  // The frame's own target model (for scan-to-scan factors and pre-alignment), built on first use.
  const TargetModel* frame_target(Frame& frame) {
    if (!frame.target && frame.source) {
      auto built = backend.build_target(*frame.source);
      if (!built) {
        spdlog::debug("frame {}: no scan-to-scan target: {}", frame.index, built.status().message());
        return nullptr;
      }
      frame.target = *built;
    }
    return frame.target.get();
  }

  RegistrationFactor* add_registration_factor(FactorType type, Frame* target_frame, Frame& source_frame) {
    std::shared_ptr<const TargetModel> target = map;
    if (type == FactorType::kScan) {
      if (frame_target(*target_frame) == nullptr) return nullptr;
      target = target_frame->target;
    }
    auto cost = std::make_shared<RegistrationFactor>(backend, target, source_frame.source, type == FactorType::kMap,
                                                     settings.registration);
    Factor f;
    f.type = type;
    f.registration = cost;
    f.record.cost = cost;
    f.source_frame = &source_frame;
    if (type == FactorType::kScan) f.record.blocks.push_back(pose_ref(*target_frame));
    f.record.blocks.push_back(pose_ref(source_frame));
    factors.push_back(std::move(f));
    return cost.get();
  }

  // What pre-alignment found for the newest frame.
  struct Prealignment {
    bool to_map = false;      ///< aligned to the map (else to the previous frame, or not at all)
    RegistrationTerms terms;  ///< the map terms at the aligned pose, when to_map
  };

  // Registers the newest frame alone, from its IMU prediction, to the map, or to the previous
  // frame when the map does not overlap enough; moves the frame there when the correction is
  // plausible (the IMU prediction over one frame interval is good to centimetres, so a large
  // correction means the alignment slid or locked onto the wrong structure).
  Prealignment prealign(Frame& f, Frame* prev) {
    Prealignment out;
    if (!settings.prealign || !f.source) return out;
    AlignSettings align_settings;
    align_settings.max_iterations = settings.prealign_iterations;
    align_settings.rotation_epsilon = 1e-4;
    align_settings.translation_epsilon = 1e-3;
    align_settings.coarse_to_fine = false;  // from the IMU prediction: already within a voxel
    const Isometry3 predicted = f.T();
    const auto plausible = [&](const Isometry3& T_world_imu) {
      const Vector6 xi = se3_log(predicted.inverse() * T_world_imu);
      return T_world_imu.matrix().allFinite() && xi.head<3>().norm() <= settings.prealign_max_rotation &&
             xi.tail<3>().norm() <= settings.prealign_max_translation;
    };
    if (map) {
      auto result = backend.align(*map, *f.source, predicted, align_settings);
      if (result && result->terms.num_points > 0 &&
          static_cast<double>(result->terms.inliers) >=
              settings.off_map_inlier_fraction * static_cast<double>(result->terms.num_points) &&
          plausible(result->T_target_source)) {
        pose_to_block(result->T_target_source, f.pose);
        out.to_map = true;
        out.terms = result->terms;
        return out;
      }
    }
    if (prev == nullptr || settings.scan_to_scan == 0) return out;
    const TargetModel* target = frame_target(*prev);
    if (target == nullptr) return out;
    const Isometry3 T_prev_world = prev->T().inverse();
    auto result = backend.align(*target, *f.source, T_prev_world * predicted, align_settings);
    if (result && result->terms.inliers > 0) {
      const Isometry3 T_world_imu = prev->T() * result->T_target_source;
      if (plausible(T_world_imu)) pose_to_block(T_world_imu, f.pose);
    }
    return out;
  }

  bool add_imu_factor(Frame& prev, Frame& next) {
    const auto [samples, count] = imu_span(prev.stamp, next.stamp);
    const Vector6 b = prev.b();
    ImuPreintegration preintegration(preintegration_settings, ImuBias::from_vector(b));
    const Status s = count > 0 ? preintegration.integrate(samples, count, prev.stamp, next.stamp)
                               : Status::error(Status::Code::kInsufficientData, "no IMU samples");
    if (!s || preintegration.delta_t() <= 0.0) {
      ++stats.imu_gaps;
      spdlog::warn("frames {} -> {}: no IMU factor ({}); the pose is held", prev.index, next.index, s.message());
      return false;
    }
    if (preintegration.longest_gap() > settings.max_imu_gap) {
      // Holding the last sample over a long gap integrates whatever turn or acceleration it caught
      // for seconds (a sensor carried away while turning at 3 rad/s came back 9 rad off and the
      // estimate then fell away at 1 m/s^2): the frame gets the hold priors instead.
      ++stats.imu_gaps;
      spdlog::warn("frames {} -> {}: IMU gap of {:.2f} s; the pose is held", prev.index, next.index,
                   preintegration.longest_gap());
      return false;
    }
    const NavState predicted = preintegration.predict(NavState{prev.T(), prev.v()}, ImuBias::from_vector(b));
    pose_to_block(predicted.T_world_imu, next.pose);
    for (int k = 0; k < 3; ++k) next.vel[k] = predicted.v_world(k);
    std::copy(prev.bias, prev.bias + 6, next.bias);

    auto cost = std::make_shared<ImuFactor>(preintegration);
    Factor f;
    f.type = FactorType::kImu;
    f.imu = cost;
    f.record.cost = cost;
    f.record.blocks = {pose_ref(prev), vel_ref(prev), bias_ref(prev), pose_ref(next), vel_ref(next)};
    factors.push_back(std::move(f));
    return true;
  }

  // Re-integrates IMU factors whose bias estimate drifted from the linearization bias.
  void refresh_imu_factors() {
    for (Factor& f : factors) {
      if (f.type != FactorType::kImu) continue;
      const Vector6 b = Eigen::Map<const Vector6>(f.record.blocks[2].data);
      const ImuBias& hat = f.imu->preintegration().bias_hat();
      if ((b.head<3>() - hat.acc).norm() < 0.05 && (b.tail<3>() - hat.gyro).norm() < 0.005) continue;
      ImuPreintegration p = f.imu->preintegration();
      p.reintegrate(ImuBias::from_vector(b));
      f.imu = std::make_shared<ImuFactor>(p);
      f.record.cost = f.imu;
    }
  }

  // Relinearizes the registration factors that moved; true when any did.
  bool relinearize_registration_factors() {
    bool any = false;
    for (Factor& f : factors) {
      if (!f.registration) continue;
      std::vector<const double*> blocks;
      for (const BlockRef& b : f.record.blocks) blocks.push_back(b.data);
      any = f.registration->relinearize(blocks.data()) || any;
    }
    return any;
  }

  void optimize() {
    if (settings.relinearize_in_solver) {
      solve();
      update_covariance();
      return;
    }
    for (Factor& f : factors) {
      if (f.registration) f.registration->set_frozen(true);
    }
    for (int round = 0; round < std::max(1, settings.solve_rounds); ++round) {
      const bool moved = relinearize_registration_factors();
      if (round > 0 && !moved) break;
      solve();
    }
    // Frozen, the registration factors answer from their linearization: no backend calls.
    update_covariance();
    for (Factor& f : factors) {
      if (f.registration) f.registration->set_frozen(false);
    }
  }

  WindowProblem problem() {
    WindowProblem p;
    p.states.reserve(3 * frames.size());
    for (auto& f : frames) {
      p.states.push_back(pose_ref(*f));
      p.states.push_back(vel_ref(*f));
      p.states.push_back(bias_ref(*f));
    }
    p.factors = records();
    p.manifold = &manifold;
    return p;
  }

  void update_covariance() {
    const auto t0 = std::chrono::steady_clock::now();
    newest_covariance = window_pose_covariance(problem(), frames.back()->pose, settings.num_threads);
    covariance_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    spdlog::debug("frame {}: position sigma {:.3f} m ({:.1f} ms)", frames.back()->index, IntegrityMonitor::position_sigma(newest_covariance), covariance_ms);
  }

  void solve() { solve_window(problem(), WindowSolveSettings{settings.max_iterations, settings.max_solver_time, settings.num_threads}); }

  void marginalize_old_frames() {
    const double window = settings.mode == EstimatorMode::kDecoupled ? 0.0 : settings.window;
    const std::size_t min_frames = static_cast<std::size_t>(std::max(settings.scan_to_scan, 1)) + 1;
    while (frames.size() > min_frames && frames.back()->stamp - frames.front()->stamp > window) {
      Frame& old = *frames.front();
      std::vector<double*> marginalized = {old.pose, old.vel, old.bias};
      auto result = marginalize(records(), marginalized);
      // Remove every factor that touches the old frame, whatever happened.
      std::vector<Factor> kept;
      for (Factor& f : factors) {
        const bool touches = std::any_of(f.record.blocks.begin(), f.record.blocks.end(), [&](const BlockRef& b) {
          return b.data == old.pose || b.data == old.vel || b.data == old.bias;
        });
        if (touches) {
          if (f.registration) evaluations_of_removed += f.registration->backend_evaluations();
        } else {
          kept.push_back(std::move(f));
        }
      }
      factors = std::move(kept);
      if (!result) {
        spdlog::warn("marginalization of frame {} failed ({}); its information is dropped", old.index, result.status().message());
      } else if (result->prior) {
        Factor p;
        p.type = FactorType::kPrior;
        p.record.cost = result->prior;
        p.record.blocks = result->prior->blocks();
        factors.push_back(std::move(p));
      }
      frames.pop_front();
      ++stats.marginalized;
    }
  }

  std::vector<FactorRecord> records() const {
    std::vector<FactorRecord> out;
    out.reserve(factors.size());
    for (const Factor& f : factors) out.push_back(f.record);
    return out;
  }

  // Status of the newest frame from its registration factors.
  TrackingStatus assess(const Frame& newest) {
    information = RegistrationInformation{};
    map_inlier_share = 0.0;
    if (!newest.source) return TrackingStatus::kDegraded;
    Matrix6 H = Matrix6::Zero();
    double map_inliers = 0.0;
    bool has_map_factor = false;
    for (const Factor& f : factors) {
      if (!f.registration || f.source_frame != &newest) continue;
      const RegistrationLinearization lin = f.registration->last_linearization();
      H += lin.terms.hessian;
      const Matrix6 used = lin.A.transpose() * lin.A;  // what the factor keeps, in the source's tangent
      (f.type == FactorType::kMap ? information.map : information.scans) += used;
      if (f.type == FactorType::kMap) {
        has_map_factor = true;
        map_inliers =
            lin.terms.num_points ? static_cast<double>(lin.terms.inliers) / static_cast<double>(lin.terms.num_points) : 0.0;
      }
    }
    // Rotation and translation separately: their units differ.
    const auto ratio = [](const Matrix3& M) {
      const Eigen::SelfAdjointEigenSolver<Matrix3> e(0.5 * (M + M.transpose()));
      return e.eigenvalues()(2) > 0.0 ? e.eigenvalues()(0) / e.eigenvalues()(2) : 0.0;
    };
    const bool degenerate =
        std::min(ratio(H.topLeftCorner<3, 3>()), ratio(H.bottomRightCorner<3, 3>())) < settings.degenerate_ratio;
    map_inlier_share = map_inliers;
    if (degenerate) return TrackingStatus::kDegraded;
    if (!has_map_factor || map_inliers < settings.off_map_inlier_fraction) return TrackingStatus::kTrackingOffMap;
    return TrackingStatus::kTrackingOnMap;
  }

  Result<FrameOutput> add_frame(std::uint64_t index, const PointCloud& cloud) {
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    FrameOutput out;
    out.index = index;
    out.stamp = cloud.stamp;
    if (!std::isfinite(cloud.stamp)) {
      ++stats.rejected_frames;
      return Status::error(Status::Code::kInvalidArgument, "frame " + std::to_string(index) + ": non-finite stamp");
    }
    if (!frames.empty() && cloud.stamp <= frames.back()->stamp) {
      ++stats.rejected_frames;
      return Status::error(Status::Code::kInvalidArgument,
                           "frame " + std::to_string(index) + ": stamp " + std::to_string(cloud.stamp) +
                               " is not after the previous frame's " + std::to_string(frames.back()->stamp) + "; refused");
    }
    if (frames.empty() && !has_initial) {
      out.status = TrackingStatus::kInitializing;
      return out;
    }

    auto frame = std::make_unique<Frame>();
    frame->index = index;
    frame->stamp = cloud.stamp;
    frame->num_points = cloud.size();
    if (static_cast<int>(cloud.size()) >= settings.min_points) {
      auto source = backend.build_source(cloud);
      if (source) {
        frame->source = *source;
      } else {
        spdlog::debug("frame {}: no registration ({})", index, source.status().message());
      }
    }
    const auto t_model = Clock::now();

    Frame& f = *frame;
    Frame* prev_frame = frames.empty() ? nullptr : frames.back().get();
    if (frames.empty()) {
      pose_to_block(initial.T_world_imu, f.pose);
      for (int k = 0; k < 3; ++k) f.vel[k] = initial.v_world(k);
      for (int k = 0; k < 6; ++k) f.bias[k] = initial.bias(k);
      frames.push_back(std::move(frame));
      for (window::Factor& p : window::initial_priors(settings, f)) factors.push_back(std::move(p));
    } else {
      Frame& prev = *frames.back();
      frames.push_back(std::move(frame));
      last_gap = 0.0;
      if (!add_imu_factor(prev, f)) {
        for (window::Factor& p : window::hold_priors(prev, f)) factors.push_back(std::move(p));
        last_gap = f.stamp - prev.stamp;
      }
      factors.push_back(window::bias_random_walk_factor(settings.imu, prev, f));
    }
    const Prealignment prealigned = prev_frame ? prealign(f, prev_frame->source ? prev_frame : nullptr) : Prealignment{};
    const auto t_prealign = Clock::now();
    if (f.source) {
      // Lost, the map factor stays: where rooms repeat it holds the frames on a consistent copy
      // of the structure, which keeps the scan merged for re-localization sharp (without it,
      // odometry alone blurred it: 49 % on the map's surface for the true place instead of 70 %).
      if (map) {
        RegistrationFactor* factor = add_registration_factor(FactorType::kMap, nullptr, f);
        if (factor && prealigned.to_map) factor->seed(f.T(), prealigned.terms);
      }
      const int n = static_cast<int>(frames.size()) - 1;
      for (int k = n - 1, added = 0; k >= 0 && added < settings.scan_to_scan; --k) {
        Frame& target = *frames[static_cast<std::size_t>(k)];
        if (!target.source) continue;
        add_registration_factor(FactorType::kScan, &target, f);
        ++added;
      }
    }
    for (auto& [name, plugin] : plugins) {
      try {
        plugin->on_frame(*this);
      } catch (const std::exception& e) {
        spdlog::error("factor plugin '{}' threw: {}", name, e.what());
      }
    }

    optimize();
    refresh_imu_factors();
    out.status = assess(f);
    out.map_inlier_share = map_inlier_share;
    if (map) {
      const IntegrityFrame newest{f.index, f.stamp, f.T()};
      const std::optional<IntegrityFrame> previous =
          prev_frame ? std::optional<IntegrityFrame>(IntegrityFrame{prev_frame->index, prev_frame->stamp, prev_frame->T()})
                     : std::nullopt;
      out.status = integrity.check(out.status, newest, previous ? &*previous : nullptr, information, newest_covariance, last_gap);
    }
    out.T_world_imu = f.T();
    if (newest_covariance) {
      out.covariance = *newest_covariance;
      out.covariance.diagonal().head<3>().array() += settings.unmodelled_rotation_sigma * settings.unmodelled_rotation_sigma;
      out.covariance.diagonal().tail<3>().array() += settings.unmodelled_position_sigma * settings.unmodelled_position_sigma;
    }
    out.v_world = f.v();
    out.acc_bias = f.b().head<3>();
    out.gyro_bias = f.b().tail<3>();
    out.num_points = f.num_points;
    const auto t_solve = Clock::now();
    marginalize_old_frames();
    prune_imu();
    ++stats.frames;

    const auto t1 = Clock::now();
    const auto ms = [](Clock::time_point a, Clock::time_point b) {
      return std::chrono::duration<double, std::milli>(b - a).count();
    };
    out.timings.preprocess_ms = ms(t0, t_model);
    out.timings.optimize_ms = ms(t_model, t1);
    out.timings.total_ms = ms(t0, t1);
    out.timings.model_ms = ms(t0, t_model);
    out.timings.prealign_ms = ms(t_model, t_prealign);
    out.timings.solve_ms = ms(t_prealign, t_solve);
    out.timings.marginalize_ms = ms(t_solve, t1);
    out.timings.covariance_ms = covariance_ms;
    return out;
  }
};

Estimator::Estimator(const EstimatorSettings& settings, const RegistrationBackend& backend,
                     std::shared_ptr<const TargetModel> map)
    : impl_(std::make_unique<Impl>(settings, backend, std::move(map))) {}
Estimator::~Estimator() = default;

void Estimator::set_initial_state(const InitialState& state) {
  impl_->initial = state;
  impl_->has_initial = true;
}
bool Estimator::has_initial_state() const { return impl_->has_initial; }
bool Estimator::initialized() const { return !impl_->frames.empty(); }
void Estimator::add_imu(const ImuSample& sample) { impl_->add_imu(sample); }
void Estimator::add_measurement(const AuxMeasurement& measurement) {
  for (auto& [name, plugin] : impl_->plugins) {
    try {
      plugin->on_measurement(measurement);
    } catch (const std::exception& e) {
      spdlog::error("factor plugin '{}' threw: {}", name, e.what());
    }
  }
}
void Estimator::add_plugin(std::shared_ptr<FactorPlugin> plugin, std::string name) {
  impl_->plugins.emplace_back(std::move(name), std::move(plugin));
}
void Estimator::set_map_footprint(std::shared_ptr<const MapFootprint> footprint) {
  impl_->integrity.set_map_footprint(std::move(footprint));
}
Result<FrameOutput> Estimator::add_frame(std::uint64_t index, const PointCloud& cloud) { return impl_->add_frame(index, cloud); }

Status Estimator::predict_motion(double begin, double end, ImuMotionPrediction& prediction) const {
  const Impl& impl = *impl_;
  if (impl.imu.empty()) {
    prediction.clear();
    return Status::error(Status::Code::kInsufficientData, "no IMU samples yet");
  }
  if (impl.frames.empty()) {
    return prediction.reset_gyro_only(impl.imu, impl.initial.bias.tail<3>(), begin, end);
  }
  const Frame& newest = *impl.frames.back();
  // Across an IMU gap longer than max_imu_gap (a driver restarted, both streams silent) the state
  // cannot be carried to the sweep: the sweep's own gyro deskews its rotation, as before the first
  // frame, rather than the frame being dropped (and every one after it, the state never moving
  // on). The window bridges the gap without an IMU factor.
  double previous = newest.stamp, longest = 0.0;
  for (const ImuSample& sample : impl.imu) {
    if (sample.stamp <= newest.stamp) continue;
    longest = std::max(longest, sample.stamp - previous);
    previous = sample.stamp;
    if (sample.stamp >= begin) break;
  }
  if (longest > impl.settings.max_imu_gap || previous < begin - impl.settings.max_imu_gap)
    return prediction.reset_gyro_only(impl.imu, newest.b().tail<3>(), begin, end);
  return prediction.reset(impl.imu, newest.stamp, NavState{newest.T(), newest.v()}, ImuBias::from_vector(newest.b()), begin, end);
}

EstimatorStats Estimator::stats() const {
  EstimatorStats s = impl_->stats;
  s.window_frames = impl_->frames.size();
  s.factors = impl_->factors.size();
  s.backend_evaluations = impl_->evaluations_of_removed;
  for (const auto& f : impl_->factors) {
    if (f.registration) s.backend_evaluations += f.registration->backend_evaluations();
  }
  return s;
}

const EstimatorSettings& Estimator::settings() const { return impl_->settings; }

}  // namespace tether
