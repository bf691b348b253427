#include <tether/engine/session.hpp>

#include <tether/engine/estimator/imu_motion.hpp>
#include <tether/engine/estimator/map_footprint.hpp>
#include <tether/engine/place_tracks.hpp>
#include <tether/log.hpp>

#include "session_log.hpp"
#include "stream_guard.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>

namespace tether {

namespace {

using Clock = std::chrono::steady_clock;
using detail::StreamGuard;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// First and last point time of a sweep [s, absolute]; the stamp for a cloud without times.
std::pair<double, double> sweep_span(const PointCloud& cloud) {
  if (!cloud.has_times()) return {cloud.stamp, cloud.stamp};
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (float t : cloud.times) {
    if (!std::isfinite(t)) continue;
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  if (lo > hi) return {cloud.stamp, cloud.stamp};
  return {cloud.stamp + static_cast<double>(lo), cloud.stamp + static_cast<double>(hi)};
}

}  // namespace

class LocalizationSession::Impl {
 public:
  explicit Impl(SessionSetup s) : setup(std::move(s)), guard(setup.live) {
    R_imu_lidar = setup.T_imu_lidar.linear().cast<float>();
    t_imu_lidar = setup.T_imu_lidar.translation().cast<float>();
    start();
  }

  // The estimator and the initializers as the setup says the run starts (again, after a reset).
  void start() {
    if (!setup.registration) return;
    estimator = make_estimator(false);
    global_init.reset();
    relocalizer.reset();
    init_from_reference = false;
    switch (setup.start) {
      case SessionSetup::Start::kPose: estimator->set_initial_state(setup.initial); break;
      case SessionSetup::Start::kFromReference: init_from_reference = true; break;
      case SessionSetup::Start::kGlobal:
        if (setup.map && setup.localizer) {
          global_init = std::make_unique<GlobalInitializer>(setup.global, *setup.registration, setup.map, *setup.localizer);
          if (setup.map_points) global_init->set_map_points(*setup.map_points);
        }
        break;
      case SessionSetup::Start::kNone: break;
    }
    if (setup.relocalize && setup.localizer && setup.map) {
      relocalizer =
          std::make_unique<GlobalInitializer>(setup.relocalize_settings, *setup.registration, setup.map, *setup.localizer);
      if (setup.map_points) relocalizer->set_map_points(*setup.map_points);
    }
    // Deskewing: scans wait for the IMU to cover their sweep, then get a motion prediction.
    const bool was_deskewing = deskewing;
    deskewing = std::any_of(setup.preprocess.begin(), setup.preprocess.end(),
                            [](const auto& stage) { return stage.second->uses_motion(); });
    if (deskewing && !was_deskewing)
      spdlog::info("deskewing: each scan with per-point times waits for the IMU to cover its sweep");
    // The deskew module extrapolates (and warns) past the prediction itself; the prediction stays
    // close to its samples, which cover every sweep the session hands out.
    ImuMotionSettings prediction_settings;
    prediction_settings.max_extrapolation = 0.005;
    prediction_settings.gravity_world = Vector3(0.0, 0.0, -setup.estimator.gravity);
    prediction = std::make_unique<ImuMotionPrediction>(prediction_settings);
  }

  // The stream jumped back in time: everything from before is dropped and the run starts over.
  void reset(const char* what, double stamp) {
    spdlog::warn(
        "{} stamped {:.3f} s, {:.3f} s before the last ({:.3f} s): the stream jumped back (a bag looping, a "
        "driver restarted); the session starts over (reset {})",
        what, stamp, guard.jumped_from() - stamp, guard.jumped_from(), stats.resets + 1);
    ++stats.resets;
    stats.reset_stamps.push_back(stamp);
    awaiting_imu.clear();
    pending.reset();
    recent_frames.clear();
    recent_imu.clear();
    recent_output.reset();
    last_imu_stamp = -std::numeric_limits<double>::infinity();
    last_relocalization = -std::numeric_limits<double>::infinity();
    failed_attempts = 0;
    candidate.reset();
    places.clear();
    requested.reset();
    current = SessionStatus{};
    start();
  }

  // Whether an event goes on: a stale one is dropped, one that jumped back resets the session.
  bool admit(StreamGuard::Verdict verdict, const char* what, double stamp) {
    if (verdict == StreamGuard::Verdict::kStale) {
      if (stats.stale_dropped++ == 0)
        spdlog::warn("{} stamped {:.3f} s, from before the stream jumped back: dropped (and any more, counted)", what, stamp);
      return false;
    }
    if (verdict == StreamGuard::Verdict::kJumpedBack) reset(what, stamp);
    return true;
  }

  // No scan for scan_timeout seconds of IMU time: the sinks hear so (the last frame's state).
  void report_no_scans(double stamp, std::vector<SessionFrame>& ready) {
    FrameOutput output = recent_output ? *recent_output : FrameOutput{};
    output.stamp = stamp;
    output.status = TrackingStatus::kNoScans;
    output.num_points = 0;
    output.map_inlier_share = 0.0;
    output.latency_ms = 0.0;
    output.timings = FrameTimings{};
    output.cloud = nullptr;
    if (current.tracking != TrackingStatus::kNoScans) {
      spdlog::warn("no scan for {:.1f} s of IMU time (since {:.2f} s): no_scans until they come back",
                   stamp - guard.silent_since(), guard.silent_since());
    }
    current.tracking = TrackingStatus::kNoScans;
    ++stats.no_scans_reports;
    ready.push_back(SessionFrame{output, {}});
  }

  std::unique_ptr<Estimator> make_estimator(bool restart) const {
    EstimatorSettings settings = setup.estimator;
    // A restart carries the lost estimator's velocity, which its IMU factors kept to centimetres
    // per second: the start's 0.5 m/s would let the position's uncertainty grow by that much a
    // second wherever the first frames do not pin it, and call the fresh estimate lost again.
    if (restart) settings.init_velocity_sigma = std::min(settings.init_velocity_sigma, 0.1);
    auto made = std::make_unique<Estimator>(settings, *setup.registration, setup.estimator_map);
    for (const auto& [name, plugin] : setup.plugins) made->add_plugin(plugin, name);
    if (setup.footprint) made->set_map_footprint(setup.footprint);
    return made;
  }

  void add_imu(ImuSample& imu, std::vector<SessionFrame>& ready) {
    if (!admit(guard.imu(imu.stamp), "an IMU sample", imu.stamp)) return;
    ++stats.imu_samples;
    if (global_init && !estimator->has_initial_state()) global_init->add_imu(imu);
    // A sensor in g: scaled to m/s^2 once the gravity estimate has told which it is.
    if (global_init && global_init->acc_scale() > 0.0 && global_init->acc_scale() != 1.0) imu.acc *= global_init->acc_scale();
    if (estimator) estimator->add_imu(imu);
    recent_imu.push_back(imu);  // for a restarted estimator (re-localization, an operator's pose)
    while (recent_imu.front().stamp < imu.stamp - 2.0) recent_imu.pop_front();
    last_imu_stamp = std::max(last_imu_stamp, imu.stamp);
    while (!awaiting_imu.empty() && awaiting_imu.front().span.second <= last_imu_stamp) {
      handle_scan(awaiting_imu.front().scan, awaiting_imu.front().span, ready);
      awaiting_imu.pop_front();
    }
    if (guard.no_scans_due(imu.stamp)) report_no_scans(imu.stamp, ready);
  }

  void add_scan(Scan& scan, std::vector<SessionFrame>& ready) {
    // Recorded data has no receipt time: the frame's latency starts here.
    if (scan.received == Clock::time_point{}) scan.received = Clock::now();
    stats.front_end_drops += scan.dropped_before;
    PointCloud& cloud = *scan.cloud;
    const bool was_silent = guard.silent();
    if (!admit(guard.scan(cloud.stamp), "a scan", cloud.stamp)) return;
    if (was_silent && !guard.silent())
      spdlog::info("scans again at {:.2f} s, {:.1f} s after the last", cloud.stamp, cloud.stamp - last_scan_stamp);
    last_scan_stamp = cloud.stamp;
    for (Eigen::Vector3f& p : cloud.points) p = R_imu_lidar * p + t_imu_lidar;
    // A deskewing chain needs the IMU over the whole sweep: the scan waits for it (in order).
    const std::pair<double, double> span = deskewing ? sweep_span(cloud) : std::make_pair(cloud.stamp, cloud.stamp);
    if (!awaiting_imu.empty() || (deskewing && cloud.has_times() && span.second > last_imu_stamp)) {
      awaiting_imu.push_back({scan, span});
      // The IMU stopped (or never came): do not hold scans for ever.
      while (awaiting_imu.size() > kMaxAwaitingScans) {
        handle_scan(awaiting_imu.front().scan, awaiting_imu.front().span, ready);
        awaiting_imu.pop_front();
      }
    } else {
      handle_scan(scan, span, ready);
    }
  }

  void add_reference(const ReferencePose& ref, std::vector<SessionFrame>& ready) {
    if (!estimator || !init_from_reference || estimator->has_initial_state()) return;
    InitialState initial;
    initial.T_world_imu = ref.T_world_imu;
    initial.v_world = setup.initial.v_world;
    estimator->set_initial_state(initial);
    if (pending && std::abs(pending->scan.cloud->stamp - ref.stamp) < 1e-6) {
      process_frame(pending->scan, pending->chain_ms, pending->stage_ms, ready);
    }
    pending.reset();
  }

  void finish(std::vector<SessionFrame>& ready) {
    // The last sweeps, with what IMU there is.
    for (WaitingScan& waiting : awaiting_imu) handle_scan(waiting.scan, waiting.span, ready);
    awaiting_imu.clear();
  }

  // Preprocessing, the global start and the from-reference wait of one scan.
  void handle_scan(Scan& scan, const std::pair<double, double>& span, std::vector<SessionFrame>& ready) {
    const auto frame_start = Clock::now();
    PointCloud& cloud = *scan.cloud;
    PreprocessContext preprocess_context;
    if (deskewing && estimator && cloud.has_times()) {
      const Status s = estimator->predict_motion(span.first, span.second, *prediction);
      if (s) {
        preprocess_context.motion = prediction.get();
      } else if (!prediction_warned) {
        spdlog::warn("frame {}: no motion prediction for deskewing ({}); further ones are not reported", scan.index, s.message());
        prediction_warned = true;
      }
    }
    std::vector<std::pair<std::string, double>> stage_ms;
    for (auto& [name, stage] : setup.preprocess) {
      const auto stage_start = Clock::now();
      Status s = stage->process(cloud, preprocess_context);
      stage_ms.emplace_back(name, ms_since(stage_start));
      if (!s) {
        spdlog::warn("frame {}: {} dropped it: {}", scan.index, name, s.message());
        ++stats.dropped_frames;
        return;
      }
    }
    const double chain_ms = ms_since(frame_start);
    if (global_init && !estimator->has_initial_state()) start_globally(cloud);
    if (estimator && init_from_reference && !estimator->has_initial_state()) {
      // Its reference pose comes right after the scan: wait for it.
      pending = PendingScan{scan, chain_ms, std::move(stage_ms)};
      return;
    }
    process_frame(scan, chain_ms, std::move(stage_ms), ready);
  }

  void start_globally(const PointCloud& cloud) {
    const std::size_t attempts = global_init->attempts();
    const std::optional<InitialState> state = global_init->add_frame(cloud);
    if (global_init->attempts() == attempts) return;
    const GlobalInitAttempt& a = global_init->last_attempt();
    stats.init.attempts = global_init->attempts();
    stats.init.compute_ms += a.gravity_ms + a.search_ms + a.refine_ms;
    if (!state) {
      spdlog::warn("global initialization at {:.2f} s (attempt {}) failed: {}; retrying", a.stamp, global_init->attempts(),
                   a.status.message());
      log_hypotheses(a);
      return;
    }
    stats.init.verified = true;
    stats.init.stamp = a.stamp;
    stats.init.gravity_ms = a.gravity_ms;
    stats.init.search_ms = a.search_ms;
    stats.init.refine_ms = a.refine_ms;
    log_global_start(a, global_init->attempts(), *state);
    estimator->set_initial_state(*state);
  }

  // The estimator's step for one preprocessed scan, then re-localization when it is lost.
  void process_frame(const Scan& scan, double chain_ms, std::vector<std::pair<std::string, double>> stage_ms,
                     std::vector<SessionFrame>& ready) {
    const std::uint64_t index = scan.index;
    const PointCloudPtr& cloud_ptr = scan.cloud;
    const PointCloud& cloud = *cloud_ptr;
    const auto frame_start = Clock::now();
    FrameOutput output;
    output.index = index;
    output.stamp = cloud.stamp;
    output.num_points = cloud.size();
    output.status = TrackingStatus::kInitializing;
    if (estimator) {
      auto result = estimator->add_frame(index, cloud);
      if (!result) {
        spdlog::warn("{}", result.status().message());
        ++stats.dropped_frames;
        return;
      }
      output = *result;
    }
    output.timings.preprocess_ms += chain_ms;
    output.timings.total_ms = chain_ms + ms_since(frame_start);
    output.latency_ms = ms_since(scan.received);
    output.dropped_scans = stats.front_end_drops;
    ++stats.frames;
    stats.points_out += cloud.size();
    current.tracking = output.status;
    current.last_stamp = output.stamp;
    output.cloud = cloud_ptr;
    ready.push_back(SessionFrame{output, std::move(stage_ms)});
    recent_output = output;
    if (relocalizer && estimator) track_for_relocalization(index, cloud_ptr, output);
  }

  void track_for_relocalization(std::uint64_t index, const PointCloudPtr& cloud_ptr, const FrameOutput& output) {
    // After a gap in the data (a kidnapping, a driver restart) the frames before it do not fit
    // with those after: the merged scan starts again.
    if (!recent_frames.empty() && output.stamp - recent_frames.back().output.stamp > estimator->settings().max_imu_gap) {
      recent_frames.clear();
      places.clear();
    }
    recent_frames.push_back(RecentFrame{cloud_ptr, output});
    const GlobalInitSettings& g = relocalizer->settings();
    while (recent_frames.front().output.stamp < output.stamp - g.scan_span - 1e-6) recent_frames.pop_front();
    // Attempts back off while they keep failing (along a corridor every one is refused and each
    // costs seconds), to 2 x retry_interval (at 4 x the demo re-localized 8 s later, on its way
    // into unmapped rooms, and its fresh biases drifted 1.4 m there); a candidate waiting for
    // its confirmation is tried again at the next interval.
    const bool asked = requested.has_value();
    if (output.status != TrackingStatus::kLost && !asked) {
      failed_attempts = 0;
      places.clear();
    }
    const double retry = g.retry_interval * (candidate || failed_attempts < 3 ? 1.0 : 2.0);
    const bool due = output.stamp - last_relocalization >= retry;
    if ((output.status == TrackingStatus::kLost && due) || (asked && (due || !candidate))) {
      last_relocalization = output.stamp;
      ++failed_attempts;  // reset by the restart (a fresh estimator is not lost)
      relocalize_at(index, *cloud_ptr, output);
    }
  }

  void relocalize_at(std::uint64_t index, const PointCloud& cloud, const FrameOutput& lost) {
    ++stats.relocalization_attempts;
    std::vector<PosedCloud> frames;
    for (const RecentFrame& f : recent_frames) {
      if (f.output.status != TrackingStatus::kInitializing) frames.push_back(PosedCloud{f.cloud, f.output.T_world_imu});
    }
    GlobalSearchHint hint;
    if (requested) {
      hint = *requested;
    } else if (setup.relocalize_radius > 0.0) {
      hint.has_position = true;
      hint.position = Vector3(lost.T_world_imu.translation().x(), lost.T_world_imu.translation().y(), 0.0);
      hint.radius = setup.relocalize_radius;
    }
    // The places followed since the earlier attempts are refined again where the estimator's motion
    // puts them; the same place leading attempt after attempt is evidence too (place_tracks.hpp).
    const std::optional<Isometry3> found = relocalizer->relocalize(frames, hint, places.predictions(lost.T_world_imu));
    const GlobalInitAttempt& a = relocalizer->last_attempt();
    std::vector<PlaceFit> fits;
    for (const VerifiedHypothesis& h : a.hypotheses) {
      if (h.inlier_fraction < relocalizer->settings().min_inlier_fraction) continue;
      fits.push_back(PlaceFit{h.T_world_imu, h.surface_fraction >= 0.0 ? h.surface_fraction : h.inlier_fraction,
                              h.pinned_ratio >= relocalizer->settings().min_pinned_ratio});
    }
    const int streak = places.leader_streak();
    const std::optional<Isometry3> followed = places.update(std::move(fits), lost.T_world_imu);
    spdlog::debug("  places followed: {}; the leader's streak {}, ahead by {:.3f}", places.size(), places.leader_streak(),
                  places.last_margin());
    if (followed) {
      candidate.reset();
      restart_at(index, cloud, lost, *followed, "the same place led " + std::to_string(streak + 1) + " attempts in a row");
      return;
    }
    // One verified place is not enough where rooms repeat: the same place must verify again at
    // the next attempt, where the estimator's own motion since then puts it (0.3 m, 3 deg).
    if (!found) {
      candidate.reset();
      requested.reset();
      spdlog::warn("{} at {:.2f} s: re-localization attempt {} failed: {}", status_word(lost), lost.stamp,
                   stats.relocalization_attempts, a.status.message());
      log_hypotheses(a);
      return;
    }
    const std::optional<Candidate> previous = candidate;
    candidate = Candidate{*found, lost.T_world_imu};
    bool confirmed = false;
    if (previous) {
      const Isometry3 expected = previous->found * previous->estimate.inverse() * lost.T_world_imu;
      const Isometry3 E = expected.inverse() * *found;
      confirmed = E.translation().norm() < 0.3 && Eigen::AngleAxisd(E.linear()).angle() < 3.0 * M_PI / 180.0;
    }
    if (!confirmed) {
      const Vector3 p = found->translation();
      spdlog::info("{} at {:.2f} s: re-localization attempt {} verified x {:.2f} y {:.2f}; waiting for it to verify again",
                   status_word(lost), lost.stamp, stats.relocalization_attempts, p.x(), p.y());
      return;
    }
    restart_at(index, cloud, lost, *found, "verified twice");
  }

  // A fresh estimator from the verified pose `found` of the lost frame; velocity and biases carried
  // over (the velocity turned with the correction), the last IMU samples replayed, this frame its first.
  void restart_at(std::uint64_t index, const PointCloud& cloud, const FrameOutput& lost, const Isometry3& found,
                  const std::string& why) {
    const GlobalInitAttempt& a = relocalizer->last_attempt();
    InitialState fresh_state;
    fresh_state.T_world_imu = found;
    fresh_state.v_world = found.linear() * lost.T_world_imu.linear().transpose() * lost.v_world;
    fresh_state.bias << lost.acc_bias, lost.gyro_bias;
    std::unique_ptr<Estimator> fresh = make_estimator(true);
    for (const ImuSample& sample : recent_imu) fresh->add_imu(sample);
    fresh->set_initial_state(fresh_state);
    if (auto first = fresh->add_frame(index, cloud); !first) {
      spdlog::warn("{} at {:.2f} s: the restarted estimator refused the frame: {}", status_word(lost), lost.stamp,
                   first.status().message());
      return;
    }
    estimator = std::move(fresh);
    recent_frames.clear();
    places.clear();
    candidate.reset();
    requested.reset();
    stats.relocalizations.push_back(SessionStats::Relocalization{lost.stamp, found});
    const Vector3 moved = found.translation() - lost.T_world_imu.translation();
    const double inliers = a.hypotheses.empty() ? 0.0 : a.hypotheses.front().inlier_fraction;
    spdlog::info(
        "re-localized at {:.2f} s (attempt {}, {}): moved {:.2f} m (x {:+.2f} y {:+.2f} z {:+.2f}), {:.0f}% inliers; "
        "search {:.0f} ms, refinement {:.0f} ms",
        lost.stamp, stats.relocalization_attempts, why, moved.norm(), moved.x(), moved.y(), moved.z(), 100.0 * inliers,
        a.search_ms, a.refine_ms);
  }

  void operator_pose(const AuxMeasurement& m) {
    if (m.value.size() != 7 || !m.value.allFinite()) {
      spdlog::warn("an operator's pose with {} values, not x y z qx qy qz qw: ignored", m.value.size());
      return;
    }
    Isometry3 T = Isometry3::Identity();
    T.translation() = m.value.head<3>();
    T.linear() = Eigen::Quaterniond(m.value[6], m.value[3], m.value[4], m.value[5]).normalized().toRotationMatrix();
    const double sigma_xy = m.covariance.rows() >= 2 && m.covariance.cols() >= 2
                                ? std::sqrt(std::max({0.0, m.covariance(0, 0), m.covariance(1, 1)}))
                                : 0.0;
    GlobalSearchHint hint;
    hint.has_position = true;
    hint.position = Vector3(T.translation().x(), T.translation().y(), 0.0);
    hint.radius = std::clamp(3.0 * sigma_xy, 2.0, 100.0);
    if (!estimator) return;
    if (global_init && !estimator->has_initial_state()) {
      global_init->set_hint(hint);
      spdlog::info("an operator's pose: the global start searches within {:.1f} m of x {:.2f} y {:.2f}", hint.radius,
                   hint.position.x(), hint.position.y());
      return;
    }
    if (relocalizer && estimator->has_initial_state()) {
      requested = hint;
      spdlog::info("an operator's pose: re-localizing within {:.1f} m of x {:.2f} y {:.2f}", hint.radius, hint.position.x(),
                   hint.position.y());
      return;
    }
    // No localizer to search with: the pose as given, at rest, the biases carried over.
    InitialState state;
    state.T_world_imu = T;
    state.v_world = Vector3::Zero();
    if (!estimator->has_initial_state()) {
      estimator->set_initial_state(state);
    } else {
      const FrameOutput* last = recent_output ? &*recent_output : nullptr;
      if (last) state.bias << last->acc_bias, last->gyro_bias;
      std::unique_ptr<Estimator> fresh = make_estimator(false);
      for (const ImuSample& sample : recent_imu) fresh->add_imu(sample);
      fresh->set_initial_state(state);
      estimator = std::move(fresh);
      recent_frames.clear();
      places.clear();
    }
    const Vector3 p = T.translation();
    spdlog::info("an operator's pose: the estimator starts again at x {:.2f} y {:.2f} z {:.2f}", p.x(), p.y(), p.z());
  }

  static const char* status_word(const FrameOutput& frame) { return frame.status == TrackingStatus::kLost ? "lost" : "asked"; }

  static constexpr std::size_t kMaxAwaitingScans = 3;

  struct WaitingScan {
    Scan scan;
    std::pair<double, double> span;  ///< the sweep's [first, last] point time
  };
  struct PendingScan {
    Scan scan;
    double chain_ms = 0.0;
    std::vector<std::pair<std::string, double>> stage_ms;
  };
  // Re-localization: the last frames with their poses (the merged scan to search with) and the
  // last IMU samples (replayed into the restarted estimator).
  struct RecentFrame {
    PointCloudConstPtr cloud;
    FrameOutput output;
  };
  // A re-localization waiting for its confirmation: the verified pose and the estimate it replaced.
  struct Candidate {
    Isometry3 found, estimate;
  };

  SessionSetup setup;
  StreamGuard guard;
  double last_scan_stamp = 0.0;  ///< [s] for the message when scans come back
  Eigen::Matrix3f R_imu_lidar;
  Eigen::Vector3f t_imu_lidar;
  std::unique_ptr<Estimator> estimator;
  std::unique_ptr<GlobalInitializer> global_init;
  std::unique_ptr<GlobalInitializer> relocalizer;
  bool init_from_reference = false;
  bool deskewing = false;
  std::unique_ptr<ImuMotionPrediction> prediction;
  bool prediction_warned = false;
  std::deque<WaitingScan> awaiting_imu;
  double last_imu_stamp = -std::numeric_limits<double>::infinity();
  std::optional<PendingScan> pending;  ///< waiting for its reference pose
  std::deque<RecentFrame> recent_frames;
  std::deque<ImuSample> recent_imu;
  std::optional<FrameOutput> recent_output;  ///< the last frame's (an operator's restart carries its biases)
  double last_relocalization = -std::numeric_limits<double>::infinity();
  std::size_t failed_attempts = 0;  ///< in a row, while lost
  std::optional<Candidate> candidate;
  PlaceTracks places;                         ///< re-localization's evidence over attempts
  std::optional<GlobalSearchHint> requested;  ///< request_relocalization()
  SessionStats stats;
  SessionStatus current;
};

LocalizationSession::LocalizationSession(SessionSetup setup) : impl_(std::make_unique<Impl>(std::move(setup))) {}
LocalizationSession::~LocalizationSession() = default;

std::vector<SessionFrame> LocalizationSession::add_imu(ImuSample sample) {
  std::vector<SessionFrame> ready;
  impl_->add_imu(sample, ready);
  return ready;
}

std::vector<SessionFrame> LocalizationSession::add_scan(Scan scan) {
  std::vector<SessionFrame> ready;
  impl_->add_scan(scan, ready);
  return ready;
}

std::vector<SessionFrame> LocalizationSession::add_reference(const ReferencePose& pose) {
  std::vector<SessionFrame> ready;
  impl_->add_reference(pose, ready);
  return ready;
}

void LocalizationSession::add_aux(const AuxMeasurement& measurement) {
  if (measurement.kind == kInitialPoseKind) return impl_->operator_pose(measurement);
  if (measurement.kind == kRelocalizeKind) {
    GlobalSearchHint hint;
    if (measurement.value.size() == 3 && measurement.value.allFinite() && measurement.value[2] > 0.0) {
      hint.has_position = true;
      hint.position = Vector3(measurement.value[0], measurement.value[1], 0.0);
      hint.radius = measurement.value[2];
    }
    const Status s = request_relocalization(hint);
    if (s) spdlog::info("an operator asked for a re-localization: at the next frame");
    if (!s) spdlog::warn("an operator asked for a re-localization: {}", s.message());
    return;
  }
  if (impl_->estimator) impl_->estimator->add_measurement(measurement);
}

std::vector<SessionFrame> LocalizationSession::finish() {
  std::vector<SessionFrame> ready;
  impl_->finish(ready);
  return ready;
}

Status LocalizationSession::request_relocalization(const GlobalSearchHint& hint) {
  if (!impl_->relocalizer || !impl_->estimator) {
    return Status::error(Status::Code::kUnsupported,
                         "re-localization needs an estimator with a map and a `global:` localizer (init.relocalize)");
  }
  impl_->requested = hint;
  return Status::ok();
}

SessionStatus LocalizationSession::status() const {
  SessionStatus s = impl_->current;
  s.initialized = impl_->estimator && impl_->estimator->has_initial_state();
  s.scans_waiting = impl_->awaiting_imu.size() + (impl_->pending ? 1 : 0);
  s.frames = impl_->stats.frames;
  s.dropped_frames = impl_->stats.dropped_frames;
  s.resets = impl_->stats.resets;
  return s;
}

SessionStats LocalizationSession::stats() const {
  SessionStats s = impl_->stats;
  if (impl_->estimator) s.estimator = impl_->estimator->stats();
  return s;
}

const EstimatorSettings* LocalizationSession::estimator_settings() const {
  return impl_->estimator ? &impl_->estimator->settings() : nullptr;
}

}  // namespace tether
