#include "simulator.hpp"

#include "rng.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace tether::sim {

ImuGenerator::ImuGenerator(const Scenario& scenario, const SplineTrajectory& trajectory)
    : settings_(scenario.imu),
      noise_(scenario.imu_noise),
      trajectory_(trajectory),
      seed_(hash_key(scenario.seed, static_cast<std::uint64_t>(Stream::kImu))),
      acc_bias_(scenario.imu_noise ? scenario.imu.acc_bias : Vector3::Zero()),
      gyro_bias_(scenario.imu_noise ? scenario.imu.gyro_bias : Vector3::Zero()) {}

ImuSample ImuGenerator::next(double t_rel, double stamp) {
  const Kinematics k = trajectory_.kinematics(t_rel);
  // Specific force: what an accelerometer feels is acceleration minus gravity, in its own frame.
  const Vector3 gravity(0.0, 0.0, -settings_.gravity);
  ImuSample s;
  s.stamp = stamp;
  s.acc = k.q_world_imu.conjugate() * (k.a_world - gravity);
  s.gyro = k.omega_imu;
  if (noise_) {
    Rng rng(hash_key(seed_, count_));
    const double dt = count_ == 0 ? 1.0 / settings_.rate : std::max(1e-9, t_rel - last_t_);
    if (count_ > 0) {
      for (int i = 0; i < 3; ++i) acc_bias_[i] += settings_.acc_bias_rw * std::sqrt(dt) * rng.normal();
      for (int i = 0; i < 3; ++i) gyro_bias_[i] += settings_.gyro_bias_rw * std::sqrt(dt) * rng.normal();
    }
    // A noise density n [unit/sqrt(Hz)] sampled every dt has standard deviation n / sqrt(dt).
    const double acc_sigma = settings_.acc_noise / std::sqrt(dt), gyro_sigma = settings_.gyro_noise / std::sqrt(dt);
    for (int i = 0; i < 3; ++i) s.acc[i] += acc_bias_[i] + acc_sigma * rng.normal();
    for (int i = 0; i < 3; ++i) s.gyro[i] += gyro_bias_[i] + gyro_sigma * rng.normal();
  }
  if (settings_.acc_range > 0.0) s.acc = s.acc.cwiseMax(-settings_.acc_range).cwiseMin(settings_.acc_range);
  if (settings_.gyro_range > 0.0) s.gyro = s.gyro.cwiseMax(-settings_.gyro_range).cwiseMin(settings_.gyro_range);
  last_t_ = t_rel;
  ++count_;
  return s;
}

Simulator::Simulator(Scenario scenario, std::unique_ptr<World> world, int num_threads)
    : scenario_(std::move(scenario)),
      world_(std::move(world)),
      sensor_(scenario_.sensor),
      num_threads_(std::max(1, num_threads)) {}

Result<std::unique_ptr<Simulator>> Simulator::create(const Scenario& scenario, int num_threads) {
  std::unique_ptr<World> world;
  const WorldSettings& w = scenario.world;
  if (w.type == "indoor") {
    world = make_indoor_world();
  } else if (w.type == "campus") {
    world = make_campus_world(w.extent, w.layout_seed, w.ground_amplitude);
  } else {
    Result<std::unique_ptr<World>> made = make_octomap_world(w.path, w.resolution, w.ground_z);
    if (!made) return made.status();
    world = std::move(made.value());
  }
  std::unique_ptr<Simulator> sim(new Simulator(scenario, std::move(world), num_threads));
  // The extrinsic as a dataset will store it, so that written and simulated data agree exactly.
  sim->scenario_.T_imu_lidar = tum_canonical(scenario.T_imu_lidar);
  double route = 0.0;
  try {
    sim->trajectory_ = make_trajectory(sim->scenario_, *sim->world_, route);
  } catch (const std::exception& e) {
    return Status::error(Status::Code::kInvalidArgument, e.what());
  }
  const double duration = scenario.duration > 0.0 ? scenario.duration : route;
  const double rate = scenario.sensor.rate;
  sim->num_scans_ = static_cast<std::size_t>(std::floor(duration * rate + 1e-9));
  sim->duration_ = static_cast<double>(sim->num_scans_) / rate;
  for (const ChallengeSpec& c : scenario.challenges)
    if (c.type == "blackout" && !c.imu) sim->dark_.emplace_back(c.start, c.end);
  for (std::size_t k = 0; k < sim->num_scans_; ++k) sim->num_emitted_scans_ += sim->scan_emitted(k) ? 1 : 0;
  // IMU samples cover the last sweep too: up to and including the end of the last frame.
  const std::int64_t end_ns = sim->scan_offset_ns(sim->num_scans_);
  const std::vector<ImuSample>& recorded = scenario.imu.recorded;
  if (recorded.empty()) {
    for (std::size_t j = 0;; ++j) {
      const std::int64_t offset = std::llround(static_cast<double>(j) * 1e9 / scenario.imu.rate);
      if (offset > end_ns) break;
      if (!sim->dark(static_cast<double>(offset) * 1e-9)) sim->imu_offsets_.push_back(offset);
    }
  } else {
    // The recording and the trajectory share a clock: time 0 is the trajectory's chosen start.
    const RecordedTrajectory& r = scenario.trajectory.recorded;
    const double t_zero = r.poses.front().stamp + r.start;
    for (std::size_t i = 0; i < recorded.size(); ++i) {
      const std::int64_t offset = std::llround((recorded[i].stamp - t_zero) * 1e9);
      if (offset < 0) continue;
      if (offset > end_ns) break;
      if (sim->dark(static_cast<double>(offset) * 1e-9)) continue;
      sim->imu_offsets_.push_back(offset);
      sim->recorded_index_.push_back(i);
    }
    if (sim->imu_offsets_.empty()) {
      return Status::error(Status::Code::kInvalidArgument,
                           scenario.imu.file + ": no IMU sample within the trajectory's window (the files must share a clock)");
    }
    const double first = static_cast<double>(sim->imu_offsets_.front()) * 1e-9;
    const double last = static_cast<double>(sim->imu_offsets_.back()) * 1e-9;
    if (first > 0.05 || last < static_cast<double>(end_ns) * 1e-9 - 0.05) {
      spdlog::warn("sim: {}: the recorded IMU covers {:.2f} to {:.2f} s of the scenario's 0 to {:.2f} s", scenario.imu.file,
                   first, last, static_cast<double>(end_ns) * 1e-9);
    }
  }
  // Route samples for the map's defects, over the whole route even when the run is cut short.
  {
    SplineTrajectory whole;
    const SplineTrajectory* path = &sim->trajectory_;
    double end = sim->duration_;
    if (scenario.duration > 0.0 && scenario.duration < route) {
      Scenario uncut = sim->scenario_;
      uncut.duration = 0.0;
      double unused = 0.0;
      try {
        whole = make_trajectory(uncut, *sim->world_, unused);
      } catch (const std::exception& e) {
        return Status::error(Status::Code::kInvalidArgument, e.what());
      }
      path = &whole;
      end = std::floor(route * rate + 1e-9) / rate;  // as the uncut run's duration
    }
    for (double t = 0.0; t < end; t += 0.5) {
      const Vector3 p = path->pose(t).translation();
      if (sim->defect_route_.empty() || (sim->defect_route_.back() - p).norm() > 1.0) sim->defect_route_.push_back(p);
    }
  }
  sim->pattern_fixed_ = scenario.sensor.model != "mid360";
  if (sim->pattern_fixed_) sim->sensor_.pattern(0, sim->fixed_pattern_);
  return sim;
}

std::int64_t Simulator::scan_offset_ns(std::size_t k) const {
  return std::llround(static_cast<double>(k) * 1e9 / scenario_.sensor.rate);
}

std::int64_t Simulator::imu_offset_ns(std::size_t j) const {
  if (j < imu_offsets_.size()) return imu_offsets_[j];
  const std::int64_t last = imu_offsets_.empty() ? 0 : imu_offsets_.back();
  const double beyond = static_cast<double>(j + (imu_offsets_.empty() ? 0 : 1) - imu_offsets_.size());
  return last + std::llround(beyond * 1e9 / scenario_.imu.rate);
}

bool Simulator::dark(double t) const {
  for (const auto& d : dark_)
    if (t >= d.first && t < d.second) return true;
  return false;
}

bool Simulator::scan_emitted(std::size_t k) const { return !dark(static_cast<double>(scan_offset_ns(k)) * 1e-9); }

ImuSample Simulator::imu_sample(std::size_t j, ImuGenerator& generator) const {
  const std::int64_t offset = imu_offset_ns(j);
  if (recorded_index_.empty()) return generator.next(static_cast<double>(offset) * 1e-9, stamp(offset));
  ImuSample s = scenario_.imu.recorded[recorded_index_[j]];
  s.stamp = stamp(offset);
  return s;
}

void Simulator::make_scan(std::size_t k, PointCloud& out) const {
  out.clear();
  const std::int64_t offset = scan_offset_ns(k);
  out.stamp = stamp(offset);
  const double t_frame = static_cast<double>(offset) * 1e-9;
  const double period = sensor_.period();
  const SensorSettings& ss = sensor_.settings();

  // Challenges that act on the points of this frame.
  std::vector<std::pair<double, double>> blackouts;
  std::vector<std::pair<std::pair<double, double>, double>> limits;
  for (const ChallengeSpec& c : scenario_.challenges) {
    if (c.end <= t_frame || c.start >= t_frame + period) continue;
    if (c.type == "blackout") blackouts.emplace_back(c.start, c.end);
    if (c.type == "degeneration" && c.max_range > 0.0) limits.push_back({{c.start, c.end}, c.max_range});
  }

  RayPattern local;
  if (!pattern_fixed_) sensor_.pattern(k, local);
  const RayPattern& pattern = pattern_fixed_ ? fixed_pattern_ : local;
  const std::size_t n = pattern.dirs.size();
  std::vector<Eigen::Vector3f> points(n);
  std::vector<float> intensities(n);
  std::vector<unsigned char> valid(n, 0);
  const std::uint64_t seed = hash_key(scenario_.seed, static_cast<std::uint64_t>(Stream::kScanNoise), k);
  const Eigen::Matrix3d R_imu_lidar = scenario_.T_imu_lidar.linear();
  const Vector3 t_imu_lidar = scenario_.T_imu_lidar.translation();

  auto work = [&](std::size_t begin, std::size_t end) {
    double cached_time = -1.0;
    Eigen::Matrix3d R_world_lidar = Eigen::Matrix3d::Identity();
    Vector3 t_world_lidar = Vector3::Zero();
    for (std::size_t i = begin; i < end; ++i) {
      const double t = t_frame + static_cast<double>(pattern.times[i]);
      bool dark = false;
      for (const auto& b : blackouts) dark |= t >= b.first && t < b.second;
      if (dark) continue;
      double max_range = ss.max_range;
      for (const auto& l : limits)
        if (t >= l.first.first && t < l.first.second) max_range = std::min(max_range, l.second);
      Rng rng(hash_key(seed, i));
      if (rng.uniform() < ss.dropout) continue;
      if (t != cached_time) {
        // Motion distortion: every point is measured from the pose at its own firing time.
        Eigen::Quaterniond q;
        Vector3 p;
        trajectory_.pose(t, q, p);
        const Eigen::Matrix3d R_world_imu = q.toRotationMatrix();
        R_world_lidar = R_world_imu * R_imu_lidar;
        t_world_lidar = R_world_imu * t_imu_lidar + p;
        cached_time = t;
      }
      const Vector3 dir = pattern.dirs[i].cast<double>();
      const Vector3 d_world = R_world_lidar * dir;
      Hit hit;
      const double sigma_max = ss.range_noise + ss.range_noise_per_m * max_range;
      if (!world_->cast(t_world_lidar, d_world, max_range + 3.0 * sigma_max, hit)) continue;
      if (hit.range < ss.min_range) continue;  // blanked: too close to measure
      const double r = hit.range + (ss.range_noise + ss.range_noise_per_m * hit.range) * rng.normal();
      if (r < ss.min_range || r > max_range) continue;
      points[i] = (r * dir).cast<float>();
      const double incidence = std::abs(hit.normal.dot(d_world));
      intensities[i] = static_cast<float>(255.0 * hit.reflectivity * (0.25 + 0.75 * incidence));
      valid[i] = 1;
    }
  };
#ifdef _OPENMP
#pragma omp parallel num_threads(num_threads_)
  {
    const std::size_t threads = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t id = static_cast<std::size_t>(omp_get_thread_num());
    work(n * id / threads, n * (id + 1) / threads);
  }
#else
  work(0, n);
#endif

  std::size_t count = 0;
  for (unsigned char v : valid) count += v;
  out.points.reserve(count);
  out.times.reserve(count);
  if (ss.intensity) out.intensities.reserve(count);
  if (ss.rings) out.rings.reserve(count);
  for (std::size_t i = 0; i < n; ++i) {
    if (!valid[i]) continue;
    out.points.push_back(points[i]);
    out.times.push_back(pattern.times[i]);
    if (ss.intensity) out.intensities.push_back(intensities[i]);
    if (ss.rings) out.rings.push_back(pattern.rings[i]);
  }
}

ReferencePose Simulator::reference(std::size_t k) const {
  const std::int64_t offset = scan_offset_ns(k);
  ReferencePose r;
  r.stamp = stamp(offset);
  r.T_world_imu = tum_canonical(trajectory_.pose(static_cast<double>(offset) * 1e-9));
  return r;
}

bool Simulator::mapped(double x, double y) const {
  const MapSettings& m = scenario_.map;
  if (m.keep && !m.keep->contains(x, y)) return false;
  for (const RegionSpec& r : m.remove)
    if (r.rect.contains(x, y)) return false;
  return true;
}

PointCloud Simulator::make_map() const {
  const MapSettings& m = scenario_.map;
  Rng rng(hash_key(scenario_.seed, static_cast<std::uint64_t>(Stream::kDefects)));

  // Defects go near where the sensor goes (the whole route, see create()).
  const std::vector<Vector3>& route = defect_route_;
  auto near_route = [&](const Vector3& p, double radius) {
    for (const Vector3& r : route)
      if ((r.head<2>() - p.head<2>()).norm() < radius) return true;
    return false;
  };

  std::unordered_set<std::uint32_t> excluded;
  if (m.missing_objects > 0) {
    const auto* analytic = dynamic_cast<const AnalyticWorld*>(world_.get());
    if (analytic != nullptr) {
      std::vector<std::uint32_t> candidates;
      std::unordered_set<std::uint32_t> seen;
      for (const Primitive& p : analytic->primitives()) {
        if (p.structural || p.object == 0 || seen.count(p.object)) continue;
        if (mapped(p.center.x(), p.center.y()) && near_route(p.center, m.defect_radius)) {
          candidates.push_back(p.object);
          seen.insert(p.object);
        }
      }
      for (int i = 0; i < m.missing_objects && !candidates.empty(); ++i) {
        const std::size_t pick = static_cast<std::size_t>(rng.uniform() * static_cast<double>(candidates.size()));
        excluded.insert(candidates[pick]);
        candidates.erase(candidates.begin() + static_cast<long>(pick));
      }
    }
  }

  std::vector<SurfacePoint> samples;
  world_->sample_surfaces(m.spacing, scenario_.seed, excluded, samples);

  if (m.phantom_objects > 0 && !route.empty()) {
    std::vector<Primitive> phantoms;
    for (int i = 0, attempts = 0; i < m.phantom_objects && attempts < 100 * m.phantom_objects; ++attempts) {
      const Vector3& anchor = route[static_cast<std::size_t>(rng.uniform() * static_cast<double>(route.size()))];
      const double angle = rng.uniform(0.0, 2.0 * M_PI), dist = rng.uniform(2.0, std::max(2.5, m.defect_radius));
      const Vector3 c(anchor.x() + dist * std::cos(angle), anchor.y() + dist * std::sin(angle), 0.0);
      // Ghosts stay off the path itself, and only where the map exists.
      if (near_route(c, 2.0) || !mapped(c.x(), c.y())) continue;
      Primitive p;
      p.type = Primitive::Type::kBox;
      const double h = rng.uniform(0.5, 2.5);
      p.half = Vector3(rng.uniform(0.25, 1.5), rng.uniform(0.25, 1.5), 0.5 * h);
      p.center = Vector3(c.x(), c.y(), world_->ground_height(c.x(), c.y()) + 0.5 * h);
      p.yaw = rng.uniform(0.0, M_PI);
      p.object = 1000000u + static_cast<std::uint32_t>(i);
      phantoms.push_back(p);
      ++i;
    }
    if (!phantoms.empty()) {
      AnalyticWorld::Settings s;
      s.bounds = world_->bounds();
      s.cell = 4.0;
      s.has_ground = false;
      AnalyticWorld ghost(s, phantoms, {});
      ghost.sample_surfaces(m.spacing, scenario_.seed + 1, {}, samples);
    }
  }

  PointCloud map;
  map.stamp = scenario_.start_stamp;
  map.points.reserve(samples.size());
  Rng noise(hash_key(scenario_.seed, static_cast<std::uint64_t>(Stream::kMap), 1));
  for (const SurfacePoint& sp : samples) {
    if (!mapped(sp.p.x(), sp.p.y())) continue;
    Eigen::Vector3f p = sp.p;
    if (m.noise > 0.0) {
      p += Eigen::Vector3f(static_cast<float>(m.noise * noise.normal()), static_cast<float>(m.noise * noise.normal()),
                           static_cast<float>(m.noise * noise.normal()));
    }
    map.points.push_back(p);
  }
  return map;
}

std::vector<DatasetInterval> Simulator::intervals() const {
  std::vector<DatasetInterval> out;
  const double t0 = scenario_.start_stamp;
  for (const ChallengeSpec& c : scenario_.challenges) {
    if (c.start >= duration_) continue;
    out.push_back({t0 + c.start, t0 + std::min(c.end, duration_), c.label});
  }
  // Unmapped stretches, found from the trajectory at the scan stamps.
  bool inside = false;
  double start = 0.0;
  std::string label = "unmapped";
  for (std::size_t k = 0; k <= num_scans_; ++k) {
    const double t = static_cast<double>(scan_offset_ns(std::min(k, num_scans_))) * 1e-9;
    const Vector3 p = trajectory_.pose(t).translation();
    const bool off = k < num_scans_ && !mapped(p.x(), p.y());
    if (off && !inside) {
      start = t;
      inside = true;
      for (const RegionSpec& r : scenario_.map.remove)
        if (r.rect.contains(p.x(), p.y())) label = r.label;
    } else if (!off && inside) {
      out.push_back({t0 + start, t0 + t, label});
      inside = false;
      label = "unmapped";
    }
  }
  std::sort(out.begin(), out.end(), [](const DatasetInterval& a, const DatasetInterval& b) {
    return a.start < b.start || (a.start == b.start && a.label < b.label);
  });
  return out;
}

double Simulator::unmapped_length() const {
  double length = 0.0;
  Vector3 prev = trajectory_.pose(0.0).translation();
  for (double t = 0.1; t <= duration_; t += 0.1) {
    const Vector3 p = trajectory_.pose(t).translation();
    if (!mapped(p.x(), p.y())) length += (p - prev).head<2>().norm();
    prev = p;
  }
  return length;
}

}  // namespace tether::sim
