#include <tether/engine/estimator/global_init.hpp>
#include <tether/lie.hpp>
#include <tether/log.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace tether {

namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

// Heading about world z [rad]: the direction of the IMU's x axis seen from above.
double heading(const Isometry3& T) {
  const Vector3 x = T.linear().col(0);
  return std::atan2(x.y(), x.x());
}

// Weakest / strongest horizontal direction of a registration Hessian's position block (tangent
// [omega; v], v in the IMU frame), seen in the world.
double horizontal_ratio(const Matrix6& hessian, const Isometry3& T_world_imu) {
  const Matrix3 R = T_world_imu.linear();
  const Eigen::Matrix2d H = (R * hessian.bottomRightCorner<3, 3>() * R.transpose()).topLeftCorner<2, 2>();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> e(0.5 * (H + H.transpose()));
  return e.eigenvalues()(1) > 0.0 ? std::max(0.0, e.eigenvalues()(0)) / e.eigenvalues()(1) : 0.0;
}

// Heading difference of two poses [rad].
double yaw_difference(const Isometry3& a, const Isometry3& b) {
  return std::abs(std::remainder(heading(a) - heading(b), 2.0 * M_PI));
}

}  // namespace

GlobalInitializer::GlobalInitializer(const GlobalInitSettings& settings, const RegistrationBackend& backend,
                                     std::shared_ptr<const TargetModel> map, GlobalLocalizer& localizer)
    : settings_(settings), backend_(backend), map_(std::move(map)), localizer_(localizer), gravity_(settings.gravity, backend) {}

GlobalInitializer::~GlobalInitializer() = default;

void GlobalInitializer::set_map_points(const PointCloud& map) {
  surface_ = VoxelIndex();
  if (!(settings_.surface_distance > 0.0)) return;
  const double inv = 1.0 / settings_.surface_distance;
  for (const Eigen::Vector3f& p : map.points) {
    std::uint64_t key;
    bool inserted = false;
    if (voxel_key(p, inv, key)) surface_.insert(key, 0, inserted);  // a set: the slot is unused
  }
}

double GlobalInitializer::surface_fraction(const std::vector<Eigen::Vector3f>& points, const Isometry3& T_world_imu) const {
  if (points.empty()) return 0.0;
  const double inv = 1.0 / settings_.surface_distance;
  const Eigen::Isometry3f T = T_world_imu.cast<float>();
  std::size_t on = 0;
  for (const Eigen::Vector3f& p : points) {
    std::uint64_t key;
    if (!voxel_key(T * p, inv, key)) continue;
    bool found = false;
    for (int o = 0; o < 27 && !found; ++o) {  // the voxel and its 26 neighbours
      std::uint64_t neighbour;
      found = offset_voxel(key, o % 3 - 1, o / 3 % 3 - 1, o / 9 - 1, neighbour) && surface_.find(neighbour) >= 0;
    }
    on += found ? 1 : 0;
  }
  return static_cast<double>(on) / static_cast<double>(points.size());
}

void GlobalInitializer::add_imu(const ImuSample& sample) { gravity_.add_imu(sample); }

std::optional<InitialState> GlobalInitializer::add_frame(const PointCloud& cloud) {
  if (const Status s = gravity_.add_frame(cloud); !s) {
    spdlog::debug("global initialization: frame at {:.3f}: {}", cloud.stamp, s.message());
  }
  clouds_.push_back(std::make_shared<const PointCloud>(cloud));
  while (!clouds_.empty() && clouds_.front()->stamp < cloud.stamp - settings_.gravity.window - 0.5) clouds_.pop_front();
  if (!gravity_.ready() || cloud.stamp - last_attempt_ < settings_.retry_interval) return std::nullopt;
  last_attempt_ = cloud.stamp;
  return attempt(cloud.stamp);
}

std::optional<VerifiedHypothesis> GlobalInitializer::search_and_verify(const std::vector<PosedCloud>& frames,
                                                                       const Isometry3& T_W_last, const GlobalSearchHint& hint,
                                                                       std::chrono::steady_clock::time_point t_search,
                                                                       const std::vector<Isometry3>& starts) {
  // The frames merged in W, and the same points in the last IMU frame for the refinement; the
  // last pinned_span seconds of them apart, for the test of what pins the last frame.
  PointCloud scan_W, scan_last, recent_last;
  const double recent_from = frames.empty() ? 0.0 : frames.back().cloud->stamp - settings_.pinned_span;
  for (const PosedCloud& frame : frames) {
    const Eigen::Isometry3f T_W = frame.T_world_imu.cast<float>();
    const Eigen::Isometry3f T_last = (T_W_last.inverse() * frame.T_world_imu).cast<float>();
    const bool recent = frame.cloud->stamp >= recent_from - 1e-6;
    for (const Eigen::Vector3f& p : frame.cloud->points) {
      scan_W.points.push_back(T_W * p);
      scan_last.points.push_back(T_last * p);
      if (recent) recent_last.points.push_back(scan_last.points.back());
    }
  }
  if (scan_W.empty()) {
    last_.status = Status::error(Status::Code::kInsufficientData, "no points to search with");
    return std::nullopt;
  }
  // Thinned at a regular stride: ten seconds of a depth camera are 300k points, and refining eight
  // hypotheses on all of them took seconds without changing the result.
  const std::size_t n = scan_W.size();
  if (settings_.max_scan_points > 0 && n > settings_.max_scan_points) {
    const std::size_t m = settings_.max_scan_points;
    for (std::size_t i = 0; i < m; ++i) {
      scan_W.points[i] = scan_W.points[i * n / m];
      scan_last.points[i] = scan_last.points[i * n / m];
    }
    scan_W.points.resize(m);
    scan_last.points.resize(m);
  }

  std::vector<PoseHypothesis> ranked;
  const Status searched = localizer_.localize(scan_W, hint, settings_.max_hypotheses, ranked);
  const auto t2 = Clock::now();
  last_.search_ms = ms_between(t_search, t2);
  if (!searched) {
    last_.status = Status::error(searched.code(), "global localizer: " + searched.message());
    return std::nullopt;
  }
  if (ranked.empty()) {
    last_.status = Status::error(Status::Code::kNotFound, "the global localizer found no hypothesis");
    return std::nullopt;
  }

  auto source = backend_.build_source(scan_last);
  if (!source) {
    last_.status = Status::error(source.status().code(), "merged scan: " + source.status().message());
    return std::nullopt;
  }
  if (settings_.max_scan_points > 0 && recent_last.size() > settings_.max_scan_points) {
    const std::size_t r = recent_last.size(), m = settings_.max_scan_points;
    for (std::size_t i = 0; i < m; ++i) recent_last.points[i] = recent_last.points[i * r / m];
    recent_last.points.resize(m);
  }
  auto recent = backend_.build_source(recent_last);  // without it (too few points), the merged scan's Hessian
  std::vector<std::pair<Isometry3, double>> inits;   // the last frame's pose in the map; the localizer's score
  for (const PoseHypothesis& h : ranked) inits.emplace_back(h.T_world_imu * T_W_last, h.score);  // T_map_W * T_W_last
  const std::size_t searched_count = inits.size();
  for (const Isometry3& T : starts) {  // a start near a searched hypothesis would refine to the same place
    bool near = false;
    for (std::size_t i = 0; i < searched_count && !near; ++i) {
      near = (inits[i].first.translation() - T.translation()).norm() < settings_.distinct_distance &&
             yaw_difference(inits[i].first, T) < settings_.distinct_yaw;
    }
    if (!near) inits.emplace_back(T, 0.0);
  }
  for (const auto& [T_init, score] : inits) {
    auto refined = backend_.align(*map_, **source, T_init, settings_.refine);
    if (!refined) continue;
    VerifiedHypothesis v;
    v.T_world_imu = refined->T_target_source;
    v.score = score;
    v.inlier_fraction = refined->terms.num_points
                            ? static_cast<double>(refined->terms.inliers) / static_cast<double>(refined->terms.num_points)
                            : 0.0;
    v.cost_per_inlier = refined->terms.inliers ? refined->terms.cost / static_cast<double>(refined->terms.inliers) : 0.0;
    RegistrationTerms recent_terms;
    const bool recent_ok = recent && backend_.evaluate(*map_, **recent, v.T_world_imu, recent_terms) && recent_terms.inliers > 0;
    v.pinned_ratio = horizontal_ratio(recent_ok ? recent_terms.hessian : refined->terms.hessian, v.T_world_imu);
    if (surface_.size() > 0) v.surface_fraction = surface_fraction(scan_last.points, v.T_world_imu);
    last_.hypotheses.push_back(v);
  }
  last_.refine_ms = ms_between(t2, Clock::now());
  // Ranked by the measure the margin is taken on.
  const auto fit = [](const VerifiedHypothesis& h) { return h.surface_fraction >= 0.0 ? h.surface_fraction : h.inlier_fraction; };
  std::sort(last_.hypotheses.begin(), last_.hypotheses.end(),
            [&](const VerifiedHypothesis& a, const VerifiedHypothesis& b) { return fit(a) > fit(b); });
  if (last_.hypotheses.empty()) {
    last_.status = Status::error(Status::Code::kNotFound, "no hypothesis could be refined against the map");
    return std::nullopt;
  }
  const VerifiedHypothesis& best = last_.hypotheses.front();
  double rival = 0.0;
  for (std::size_t i = 1; i < last_.hypotheses.size(); ++i) {
    const VerifiedHypothesis& h = last_.hypotheses[i];
    const bool distinct = (h.T_world_imu.translation() - best.T_world_imu.translation()).norm() > settings_.distinct_distance ||
                          yaw_difference(h.T_world_imu, best.T_world_imu) > settings_.distinct_yaw;
    if (distinct) {
      rival = fit(h);
      break;
    }
  }
  char buffer[160];
  if (best.inlier_fraction < settings_.min_inlier_fraction) {
    std::snprintf(buffer, sizeof(buffer), "the best hypothesis keeps %.0f%% of the scan on the map (at least %.0f%% needed)",
                  100.0 * best.inlier_fraction, 100.0 * settings_.min_inlier_fraction);
    last_.status = Status::error(Status::Code::kNotFound, buffer);
    return std::nullopt;
  }
  if (best.pinned_ratio < settings_.min_pinned_ratio) {
    std::snprintf(buffer, sizeof(buffer),
                  "the best hypothesis is not pinned along the map (horizontal information %.1e of its strongest "
                  "direction; %.0e needed): a corridor",
                  best.pinned_ratio, settings_.min_pinned_ratio);
    last_.status = Status::error(Status::Code::kDegenerate, buffer);
    return std::nullopt;
  }
  if (fit(best) - rival < settings_.min_margin) {
    std::snprintf(buffer, sizeof(buffer), "ambiguous: the best hypothesis keeps %.0f%% of the scan %s, another place %.0f%%",
                  100.0 * fit(best), best.surface_fraction >= 0.0 ? "on the map's surface" : "on the map", 100.0 * rival);
    last_.status = Status::error(Status::Code::kNotFound, buffer);
    return std::nullopt;
  }
  return best;
}

std::optional<Isometry3> GlobalInitializer::relocalize(const std::vector<PosedCloud>& frames, const GlobalSearchHint& hint,
                                                       const std::vector<Isometry3>& also_refine) {
  last_ = GlobalInitAttempt{};
  if (frames.empty() || !frames.back().cloud) {
    last_.status = Status::error(Status::Code::kInsufficientData, "no frames to relocalize with");
    return std::nullopt;
  }
  last_.stamp = frames.back().cloud->stamp;
  // W: the map frame moved to the last frame and turned to its heading (gravity-aligned as the
  // map is; the localizer searches x, y, yaw in it).
  const Isometry3& T_map_last = frames.back().T_world_imu;
  Isometry3 T_map_W = Isometry3::Identity();
  T_map_W.linear() = Eigen::AngleAxisd(heading(T_map_last), Vector3::UnitZ()).toRotationMatrix();
  T_map_W.translation() = T_map_last.translation();
  const Isometry3 T_W_map = T_map_W.inverse();
  std::vector<PosedCloud> posed;
  posed.reserve(frames.size());
  for (const PosedCloud& frame : frames) {
    if (frame.cloud) posed.push_back(PosedCloud{frame.cloud, T_W_map * frame.T_world_imu});
  }
  const std::optional<VerifiedHypothesis> verified =
      search_and_verify(posed, T_W_map * T_map_last, hint, Clock::now(), also_refine);
  if (!verified) return std::nullopt;
  last_.status = Status::ok();
  return verified->T_world_imu;
}

std::optional<InitialState> GlobalInitializer::attempt(double stamp) {
  ++attempts_;
  last_ = GlobalInitAttempt{};
  last_.stamp = stamp;
  const auto t0 = Clock::now();
  auto gravity = gravity_.estimate();
  const auto t1 = Clock::now();
  last_.gravity_ms = ms_between(t0, t1);
  if (!gravity) {
    last_.status = Status::error(gravity.status().code(), "gravity estimation: " + gravity.status().message());
    return std::nullopt;
  }
  acc_scale_ = gravity->acc_scale;

  // The window's last frames, posed in the gravity-aligned frame W (origin at the last IMU
  // position, yaw 0 there).
  std::vector<PosedCloud> posed;
  for (const ReferencePose& pose : gravity->trajectory) {
    if (pose.stamp < gravity->stamp - settings_.scan_span - 1e-6) continue;
    const auto it = std::find_if(clouds_.begin(), clouds_.end(),
                                 [&](const PointCloudConstPtr& c) { return std::abs(c->stamp - pose.stamp) < 1e-6; });
    if (it != clouds_.end()) posed.push_back(PosedCloud{*it, pose.T_world_imu});
  }
  const std::optional<VerifiedHypothesis> verified = search_and_verify(posed, gravity->T_world_imu, settings_.hint, t1);
  if (!verified) return std::nullopt;
  const VerifiedHypothesis best = *verified;
  last_.status = Status::ok();
  last_.window_bias = gravity->bias;
  const Vector3 gravity_map = best.T_world_imu.linear().transpose() * Vector3(0.0, 0.0, -1.0);
  last_.map_gravity_deg =
      std::atan2(gravity->gravity_imu.cross(gravity_map).norm(), gravity->gravity_imu.dot(gravity_map)) * 180.0 / M_PI;
  if (settings_.map_gravity_sigma > 0.0) {
    // The same window, its attitude from the map: bias and velocity consistent with the pose.
    const auto t3 = Clock::now();
    auto consistent = gravity_.estimate_given_gravity(gravity_map, settings_.map_gravity_sigma);
    if (consistent) {
      gravity = std::move(consistent);
    } else {
      spdlog::warn("global initialization: velocity and biases with the map's gravity direction: {}; the window's are kept",
                   consistent.status().message());
    }
    last_.gravity_ms += ms_between(t3, Clock::now());
  }
  last_.bias = gravity->bias;
  InitialState state;
  state.T_world_imu = best.T_world_imu;
  // W -> map: a yaw (and the small tilt left between the two attitudes).
  const Matrix3 R_map_W = best.T_world_imu.linear() * gravity->T_world_imu.linear().transpose();
  state.v_world = R_map_W * gravity->v_world;
  state.bias = gravity->bias.vector();
  return state;
}

}  // namespace tether
