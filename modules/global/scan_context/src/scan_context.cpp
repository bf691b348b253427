// global/scan_context: 4-DoF (x, y, z, yaw) global localization by place recognition, after
// G. Kim and A. Kim, "Scan Context: Egocentric Spatial Descriptor for Place Recognition within 3D
// Point Cloud Map", IROS 2018:
//  - set_map(): places on a grid over the map's footprint (place_spacing), each at the local
//    ground (ground.hpp); per place the polar descriptor of the map points within max_radius,
//    rings x sectors bins holding the greatest height above that ground, and its ring key (one
//    rotation-invariant value per ring). A sector's rings behind something taller than the sensor
//    are cleared (occlusion): the map holds what a sensor at the place cannot see. All of it is
//    cached next to the map;
//  - localize(): the same descriptor of the gravity-aligned scan, the `candidates` places whose
//    ring keys are nearest, per candidate the column shift of least distance (the mean cosine
//    distance over the scan's occupied sectors, so that a narrow field of view compares what it
//    sees) giving the yaw; hypotheses at (place, yaw), ranked by that distance. Each is moved by
//    a short 4-DoF ICP against the map's points (refine_iterations; 0: the raw place pose, up to
//    half a place_spacing away) and given its overlap, the fraction of scan points within
//    inlier_distance of the map.
// Everything is deterministic: threads work on separate places or candidates.
#include "descriptor.hpp"
#include "point_grid.hpp"
#include "pyramid_cache.hpp"
#include "pyramid_localizer.hpp"
#include "voxel_downsample.hpp"

#include <tether/cache_file.hpp>
#include <tether/global_localizer.hpp>
#include <tether/settings_table.hpp>

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>
#include <thread>
#include <unordered_map>

namespace tether::global {
namespace {

using scan_context::DescriptorShape;
using scan_context::PointGrid;
using scan_context::Points;

/// Parameters of global/scan_context.
struct ScanContextSettings {
  int rings = 20;                 ///< radial bins
  int sectors = 60;               ///< azimuthal bins (6 deg each)
  double max_radius = 20.0;       ///< [m] of the descriptor
  double place_spacing = 1.0;     ///< [m] of the grid of map places
  double sensor_height = 1.3;     ///< [m] above the local ground, of the map places
  double max_height = 10.0;       ///< [m] above the ground: higher points are ignored (ceilings indoors)
  bool occlusion = true;          ///< clear a sector's rings behind a bin taller than the sensor
  double map_voxel = 0.2;         ///< [m] the map (and scan) are downsampled to one point per voxel
  double structure_height = 0.3;  ///< [m] scan points this far above the scan's ground are structure
  int min_structure = 30;         ///< fewer structure points in the scan: no hypotheses
  int min_sectors = 3;            ///< fewer occupied scan sectors: no hypotheses
  int candidates = 0;             ///< places compared by column shift (nearest ring keys); 0: all (see the README)
  int refined = 24;               ///< the best candidates by descriptor distance refined and given an overlap
  bool rank_by_overlap = false;   ///< rank the refined by overlap instead of descriptor distance
  int max_hypotheses = 8;         ///< at most this many returned (and no more than asked)
  int refine_iterations = 30;     ///< 4-DoF point-to-point ICP iterations per hypothesis (0: none)
  double inlier_distance = 0.3;   ///< [m] overlap distance (and the ICP's last correspondence distance)
  double refine_distance = 1.0;   ///< [m] the ICP's first correspondence distance
  int max_scan_points = 1500;     ///< scan points used by the ICP and the overlap
  double nms_distance = 0.5;      ///< [m] hypotheses closer than this...
  double nms_yaw_deg = 5.0;       ///< [deg] ...and closer in yaw are one (the better is kept)
  int threads = 0;                ///< 0: the pipeline's
};

/// A place of the map: its position (x, y, and the ground's z) and descriptor.
struct Place {
  std::array<float, 3> xyz{};
};

class ScanContext final : public GlobalLocalizer {
 public:
  static const SettingsTable<ScanContextSettings>& settings_table() {
    using S = ScanContextSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("rings", "", "radial bins of the descriptor", &S::rings).range(2, 200);
      t.add("sectors", "", "azimuthal bins of the descriptor (the yaw's resolution before refinement)", &S::sectors)
          .range(8, 720);
      t.add("max_radius", "m", "radius of the descriptor", &S::max_radius).range(1.0, 500.0);
      t.add("place_spacing", "m", "spacing of the grid of map places", &S::place_spacing).range(0.1, 100.0);
      t.add("sensor_height", "m", "height of the map places above the local ground (the sensor's)", &S::sensor_height)
          .range(0.0, 20.0);
      t.add("max_height", "m", "points higher than this above the ground are ignored (ceilings)", &S::max_height)
          .range(0.1, 500.0);
      t.add("occlusion", "", "clear a sector's rings behind a bin taller than the sensor", &S::occlusion);
      t.add("map_voxel", "m", "map and scan are downsampled to one point per voxel of this edge", &S::map_voxel)
          .range(0.01, 10.0);
      t.add("structure_height", "m", "scan points this far above the scan's ground are structure", &S::structure_height)
          .range(0.0, 10.0);
      t.add("min_structure", "", "fewer structure points in the scan than this: no hypotheses", &S::min_structure)
          .range(0, 1000000);
      t.add("min_sectors", "", "fewer occupied scan sectors than this: no hypotheses", &S::min_sectors).range(1, 720);
      t.add("candidates", "", "places compared by column shift (those of the nearest ring keys); 0 = all", &S::candidates)
          .range(0, 10000000);
      t.add("refined", "", "the best candidates by descriptor distance refined by ICP and given an overlap", &S::refined)
          .range(1, 100000);
      t.add("rank_by_overlap", "", "rank the refined hypotheses by overlap (else by descriptor distance)", &S::rank_by_overlap);
      t.add("max_hypotheses", "", "hypotheses returned at most (and no more than the engine asks)", &S::max_hypotheses)
          .range(1, 1000);
      t.add("refine_iterations", "", "4-DoF ICP iterations per hypothesis against the map (0: the place's pose)",
            &S::refine_iterations)
          .range(0, 200);
      t.add("inlier_distance", "m", "a scan point within this of the map overlaps it (the ICP's last distance)",
            &S::inlier_distance)
          .range(0.01, 10.0);
      t.add("refine_distance", "m", "the ICP's first correspondence distance", &S::refine_distance).range(0.01, 20.0);
      t.add("max_scan_points", "", "scan points used by the ICP and the overlap (regular stride)", &S::max_scan_points)
          .range(10, 1000000);
      t.add("nms.distance", "m", "hypotheses closer than this...", &S::nms_distance).range(0.0, 1000.0);
      t.add("nms.yaw", "deg", "...and closer in yaw are one (the better is kept)", &S::nms_yaw_deg).range(0.0, 180.0);
      t.add("threads", "", "threads for the map's places and the refinement; 0 = the pipeline's", &S::threads).range(0, 256);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    ScanContextSettings s;
    if (Status read = settings_table().read(params, s); !read) return read;
    if (s.refine_distance < s.inlier_distance) {
      return invalid_param(params["refine_distance"], "refine_distance must not be below inlier_distance");
    }
    settings_ = s;
    num_threads_ = std::max(1, s.threads > 0 ? s.threads : context.num_threads);
    return Status::ok();
  }

  Status set_map(const PointCloud& map, const std::string& cache_path) override {
    const auto start = std::chrono::steady_clock::now();
    ready_ = false;
    Points finite;
    finite.reserve(map.size());
    for (const Eigen::Vector3f& p : map.points) {
      if (p.allFinite()) finite.push_back(p);
    }
    if (finite.empty()) return Status::error(Status::Code::kInsufficientData, "scan_context: the map has no (finite) points");
    const Points down = voxel_downsample(finite, settings_.map_voxel);
    const std::string key = cache_key(map);
    std::string file;
    bool loaded = false;
    if (!cache_path.empty()) {
      file = cache_file_name(cache_path, "scan_context", key);
      auto read = read_cache_file(file, kMagic, key);
      if (read && decode(*read)) {
        loaded = true;
        spdlog::info("scan_context: map places loaded from {}", file);
      } else if (!read && read.status().code() != Status::Code::kNotFound) {
        spdlog::warn("scan_context: cache {} not used ({}); rebuilding", file, read.status().message());
      } else if (read) {
        spdlog::warn("scan_context: cache {} not used (bad payload); rebuilding", file);
      }
    }
    if (!loaded) {
      build_places(down);
      if (!file.empty()) {
        const Status saved = write_cache_file(file, kMagic, key, encode());
        if (!saved) spdlog::warn("scan_context: map cache not written: {}", saved.message());
      }
    }
    if (places_.empty()) {
      return Status::error(Status::Code::kInsufficientData, "scan_context: the map gave no place with a descriptor");
    }
    map_grid_.build(down, settings_.refine_distance);
    ready_ = true;
    spdlog::info("scan_context: {} map points, {} places at {} m, {} in {:.0f} ms", down.size(), places_.size(),
                 settings_.place_spacing, loaded ? "loaded" : "built", elapsed_ms(start));
    return Status::ok();
  }

  Status localize(const PointCloud& scan, const GlobalSearchHint& hint, std::size_t max_hypotheses,
                  std::vector<PoseHypothesis>& ranked) override {
    ranked.clear();
    if (Status checked = check_localize("scan_context", ready_, scan); !checked) return checked;
    if (max_hypotheses == 0) return Status::ok();
    const ScanContextSettings& s = settings_;
    const auto t0 = std::chrono::steady_clock::now();
    const Points down = voxel_downsample(scan.points, s.map_voxel);
    if (down.empty()) return Status::ok();

    // The scan's ground: structure above it, and the sensor's height over it.
    GroundField::Settings gs;
    gs.plane_fallback = true;
    const GroundField ground = GroundField::estimate(down, gs);
    std::size_t structure = 0;
    for (const Eigen::Vector3f& p : down) structure += p.z() - ground.height(p.x(), p.y()) > s.structure_height ? 1 : 0;
    if (structure < static_cast<std::size_t>(s.min_structure)) {
      spdlog::debug("scan_context: {} structure points in the scan (< {}): no hypotheses", structure, s.min_structure);
      return Status::ok();
    }
    float height = -ground.height(0.0f, 0.0f);
    if (!std::isfinite(height) || height < 0.0f || height > 3.0f * static_cast<float>(s.sensor_height) + 1.0f) {
      height = static_cast<float>(s.sensor_height);
    }
    // Heights above the ground under the sensor, as the map's places have them.
    const std::vector<float> query = scan_context::describe(down, Eigen::Vector3f(0.0f, 0.0f, -height), shape());
    std::vector<int> occupied;  // the scan's occupied sectors
    for (int j = 0; j < s.sectors; ++j) {
      if (scan_context::column_norm(query, j, shape()) > 0.0f) occupied.push_back(j);
    }
    if (occupied.size() < static_cast<std::size_t>(s.min_sectors)) {
      spdlog::debug("scan_context: {} occupied sectors (< {}): no hypotheses", occupied.size(), s.min_sectors);
      return Status::ok();
    }
    const std::vector<float> query_key = scan_context::ring_key(query, shape());

    // Candidate places: within the hint's circle, by ring-key distance.
    const bool hinted = hint.has_position && hint.radius > 0.0;
    std::vector<std::pair<float, std::uint32_t>> by_key;
    for (std::size_t i = 0; i < places_.size(); ++i) {
      const Place& p = places_[i];
      if (hinted && std::hypot(p.xyz[0] - hint.position.x(), p.xyz[1] - hint.position.y()) > hint.radius) continue;
      float d = 0.0f;
      for (int r = 0; r < s.rings; ++r) {
        if (query_key[static_cast<std::size_t>(r)] <= 0.0f) continue;  // rings the scan does not see
        const float e = query_key[static_cast<std::size_t>(r)] - keys_[i * static_cast<std::size_t>(s.rings) + r];
        d += e * e;
      }
      by_key.emplace_back(d, static_cast<std::uint32_t>(i));
    }
    const std::size_t n_candidates =
        s.candidates > 0 ? std::min<std::size_t>(by_key.size(), static_cast<std::size_t>(s.candidates)) : by_key.size();
    std::partial_sort(by_key.begin(), by_key.begin() + static_cast<std::ptrdiff_t>(n_candidates), by_key.end());
    by_key.resize(n_candidates);

    // Column shift per candidate: the yaw and the descriptor distance.
    struct Candidate {
      std::uint32_t place;
      double distance;
      double yaw;
      Eigen::Isometry3d T;
      double overlap;
    };
    std::vector<Candidate> candidates;
    candidates.reserve(by_key.size());
    const double sector = 2.0 * M_PI / s.sectors;
    std::vector<double> dist(static_cast<std::size_t>(s.sectors));
    const DescriptorShape sh = shape();
    for (const auto& [key_distance, i] : by_key) {
      (void)key_distance;
      const float* m = &descriptors_[static_cast<std::size_t>(i) * sh.cells()];
      int best = 0;
      for (int shift = 0; shift < s.sectors; ++shift) {
        dist[static_cast<std::size_t>(shift)] = scan_context::shift_distance(query, occupied, m, shift, sh);
        if (dist[static_cast<std::size_t>(shift)] < dist[static_cast<std::size_t>(best)]) best = shift;
      }
      // Sub-sector yaw: the parabola through the best shift and its neighbours.
      const double a = dist[static_cast<std::size_t>((best + s.sectors - 1) % s.sectors)];
      const double b = dist[static_cast<std::size_t>(best)];
      const double c = dist[static_cast<std::size_t>((best + 1) % s.sectors)];
      const double den = a - 2.0 * b + c;
      const double offset = den > 1e-12 ? std::clamp(0.5 * (a - c) / den, -0.5, 0.5) : 0.0;
      const double yaw = std::remainder((best + offset) * sector, 2.0 * M_PI);
      Candidate cand{i, b, yaw, Eigen::Isometry3d::Identity(), 0.0};
      cand.T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const Place& p = places_[i];
      cand.T.translation() = Eigen::Vector3d(p.xyz[0], p.xyz[1], static_cast<double>(p.xyz[2]) + height);
      candidates.push_back(cand);
    }
    std::stable_sort(candidates.begin(), candidates.end(),
                     [](const Candidate& x, const Candidate& y) { return x.distance < y.distance; });
    candidates.resize(std::min(candidates.size(), static_cast<std::size_t>(s.refined)));
    const auto t1 = std::chrono::steady_clock::now();

    // Refinement and overlap, each candidate on its own (deterministic whatever the threads).
    Points probe;
    const std::size_t n_probe = std::min(down.size(), static_cast<std::size_t>(s.max_scan_points));
    for (std::size_t i = 0; i < n_probe; ++i) probe.push_back(down[i * down.size() / n_probe]);
    const auto refine_some = [&](std::size_t first, std::size_t step) {
      for (std::size_t i = first; i < candidates.size(); i += step) {
        candidates[i].T = refine(probe, candidates[i].T);
        candidates[i].overlap = overlap(probe, candidates[i].T);
      }
    };
    const std::size_t workers = std::max<std::size_t>(1, std::min<std::size_t>(num_threads_, candidates.size()));
    std::vector<std::thread> pool;
    for (std::size_t t = 1; t < workers; ++t) pool.emplace_back(refine_some, t, workers);
    refine_some(0, workers);
    for (std::thread& th : pool) th.join();

    if (s.rank_by_overlap) {
      std::stable_sort(candidates.begin(), candidates.end(),
                       [](const Candidate& x, const Candidate& y) { return x.overlap > y.overlap; });
    }
    const std::size_t limit = std::min<std::size_t>(max_hypotheses, static_cast<std::size_t>(s.max_hypotheses));
    const double nms_yaw = s.nms_yaw_deg * M_PI / 180.0;
    for (const Candidate& c : candidates) {
      if (ranked.size() >= limit) break;
      if (hinted && (c.T.translation().head<2>() - hint.position.head<2>()).norm() > hint.radius) continue;
      bool duplicate = false;
      for (const PoseHypothesis& h : ranked) {
        const double dyaw = std::abs(std::remainder(yaw_of(h.T_world_imu) - yaw_of(c.T), 2.0 * M_PI));
        duplicate =
            duplicate || ((h.T_world_imu.translation() - c.T.translation()).head<2>().norm() < s.nms_distance && dyaw < nms_yaw);
      }
      if (duplicate) continue;
      PoseHypothesis h;
      h.T_world_imu = c.T;
      h.score = 1.0 - c.distance;
      h.overlap = c.overlap;
      ranked.push_back(h);
    }
    spdlog::debug(
        "scan_context: {} scan points ({} structure), {} occupied sectors, {} candidates, {} hypotheses (best distance {:.3f}, "
        "overlap {:.3f}); descriptors {:.0f} ms, refinement {:.0f} ms",
        down.size(), structure, occupied.size(), candidates.size(), ranked.size(), ranked.empty() ? 0.0 : 1.0 - ranked[0].score,
        ranked.empty() ? 0.0 : ranked[0].overlap, std::chrono::duration<double, std::milli>(t1 - t0).count(), elapsed_ms(t1));
    return Status::ok();
  }

 private:
  static constexpr char kMagic[8] = {'T', 'S', 'C', 'T', 'X', 'M', 'P', '1'};

  DescriptorShape shape() const {
    const ScanContextSettings& s = settings_;
    return {s.rings, s.sectors, s.max_radius, s.max_height, s.sensor_height, s.occlusion};
  }
  std::size_t cells() const { return shape().cells(); }

  static double yaw_of(const Eigen::Isometry3d& T) { return std::atan2(T.linear()(1, 0), T.linear()(0, 0)); }

  /// Places on the grid over the map's footprint, their descriptors and ring keys.
  void build_places(const Points& down) {
    const ScanContextSettings& s = settings_;
    places_.clear();
    descriptors_.clear();
    keys_.clear();
    const GroundField ground = GroundField::estimate(down, GroundField::Settings{});
    // Footprint: grid cells of place_spacing holding map points; the points in 2D buckets.
    const double spacing = s.place_spacing;
    std::unordered_map<std::uint64_t, int> footprint;
    const auto key2 = [](std::int64_t x, std::int64_t y) {
      return (static_cast<std::uint64_t>(x + (1 << 30)) << 32) | static_cast<std::uint64_t>(y + (1 << 30));
    };
    std::vector<std::array<std::int64_t, 2>> cells;
    for (const Eigen::Vector3f& p : down) {
      const std::int64_t cx = static_cast<std::int64_t>(std::floor(p.x() / spacing));
      const std::int64_t cy = static_cast<std::int64_t>(std::floor(p.y() / spacing));
      if (footprint.emplace(key2(cx, cy), 1).second) cells.push_back({cx, cy});
    }
    std::sort(cells.begin(), cells.end());
    const double bucket = std::max(1.0, s.max_radius / 8.0);
    std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> buckets;
    for (std::size_t i = 0; i < down.size(); ++i) {
      const std::int64_t bx = static_cast<std::int64_t>(std::floor(down[i].x() / bucket));
      const std::int64_t by = static_cast<std::int64_t>(std::floor(down[i].y() / bucket));
      buckets[key2(bx, by)].push_back(static_cast<std::uint32_t>(i));
    }
    std::vector<Place> candidates;
    for (const auto& c : cells) {
      Place p;
      p.xyz[0] = static_cast<float>((static_cast<double>(c[0]) + 0.5) * spacing);
      p.xyz[1] = static_cast<float>((static_cast<double>(c[1]) + 0.5) * spacing);
      p.xyz[2] = ground.height(p.xyz[0], p.xyz[1]);
      if (std::isfinite(p.xyz[2])) candidates.push_back(p);
    }
    std::vector<std::vector<float>> described(candidates.size());
    const auto work = [&](std::size_t first, std::size_t step) {
      Points near;
      for (std::size_t i = first; i < candidates.size(); i += step) {
        const Place& p = candidates[i];
        near.clear();
        const std::int64_t bx0 = static_cast<std::int64_t>(std::floor((p.xyz[0] - s.max_radius) / bucket));
        const std::int64_t bx1 = static_cast<std::int64_t>(std::floor((p.xyz[0] + s.max_radius) / bucket));
        const std::int64_t by0 = static_cast<std::int64_t>(std::floor((p.xyz[1] - s.max_radius) / bucket));
        const std::int64_t by1 = static_cast<std::int64_t>(std::floor((p.xyz[1] + s.max_radius) / bucket));
        for (std::int64_t bx = bx0; bx <= bx1; ++bx) {
          for (std::int64_t by = by0; by <= by1; ++by) {
            const auto it = buckets.find(key2(bx, by));
            if (it == buckets.end()) continue;
            for (std::uint32_t j : it->second) near.push_back(down[j]);
          }
        }
        described[i] = scan_context::describe(near, Eigen::Vector3f(p.xyz[0], p.xyz[1], p.xyz[2]), shape());
      }
    };
    const std::size_t workers = std::max<std::size_t>(1, std::min<std::size_t>(num_threads_, candidates.size()));
    std::vector<std::thread> pool;
    for (std::size_t t = 1; t < workers; ++t) pool.emplace_back(work, t, workers);
    work(0, workers);
    for (std::thread& th : pool) th.join();
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      int occupied = 0;
      for (int j = 0; j < s.sectors; ++j) occupied += scan_context::column_norm(described[i], j, shape()) > 0.0f ? 1 : 0;
      if (occupied < s.min_sectors) continue;
      places_.push_back(candidates[i]);
      descriptors_.insert(descriptors_.end(), described[i].begin(), described[i].end());
      const std::vector<float> k = scan_context::ring_key(described[i], shape());
      keys_.insert(keys_.end(), k.begin(), k.end());
    }
  }

  /// 4-DoF point-to-point ICP (x, y, z, yaw), the correspondence distance shrinking from
  /// refine_distance to inlier_distance.
  Eigen::Isometry3d refine(const Points& probe, Eigen::Isometry3d T) const {
    const int n = settings_.refine_iterations;
    for (int it = 0; it < n; ++it) {
      const double f = n > 1 ? static_cast<double>(it) / (n - 1) : 1.0;
      const float max_d =
          static_cast<float>(settings_.refine_distance + f * (settings_.inlier_distance - settings_.refine_distance));
      const Eigen::Isometry3f Tf = T.cast<float>();
      std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
      pairs.reserve(probe.size());
      Eigen::Vector3f m;
      for (const Eigen::Vector3f& q : probe) {
        const Eigen::Vector3f p = Tf * q;
        if (map_grid_.nearest(p, max_d, m)) pairs.emplace_back(p.cast<double>(), m.cast<double>());
      }
      if (pairs.size() < 10) break;
      Eigen::Vector3d cp = Eigen::Vector3d::Zero(), cm = Eigen::Vector3d::Zero();
      for (const auto& [p, mm] : pairs) {
        cp += p;
        cm += mm;
      }
      cp /= static_cast<double>(pairs.size());
      cm /= static_cast<double>(pairs.size());
      double sxx = 0.0, sxy = 0.0;
      for (const auto& [p, mm] : pairs) {
        const Eigen::Vector2d a = (p - cp).head<2>(), b = (mm - cm).head<2>();
        sxx += a.dot(b);
        sxy += a.x() * b.y() - a.y() * b.x();
      }
      const double dyaw = std::atan2(sxy, sxx);
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      step.linear() = Eigen::AngleAxisd(dyaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      step.translation() = cm - step.linear() * cp;
      T = step * T;
      if (std::abs(dyaw) < 1e-6 && step.translation().norm() < 1e-4) break;
    }
    return T;
  }

  /// The fraction of `probe`, moved by T, within inlier_distance of a map point.
  double overlap(const Points& probe, const Eigen::Isometry3d& T) const {
    if (probe.empty()) return 0.0;
    const Eigen::Isometry3f Tf = T.cast<float>();
    const float max_d = static_cast<float>(settings_.inlier_distance);
    std::size_t hits = 0;
    Eigen::Vector3f m;
    for (const Eigen::Vector3f& q : probe) hits += map_grid_.nearest(Tf * q, max_d, m) ? 1 : 0;
    return static_cast<double>(hits) / static_cast<double>(probe.size());
  }

  std::string cache_key(const PointCloud& map) const {
    std::ostringstream k;
    k.precision(17);
    const ScanContextSettings& s = settings_;
    k << "scan_context/1 rings=" << s.rings << " sectors=" << s.sectors << " max_radius=" << s.max_radius
      << " place_spacing=" << s.place_spacing << " sensor_height=" << s.sensor_height << " max_height=" << s.max_height
      << " occlusion=" << s.occlusion << " map_voxel=" << s.map_voxel << " min_sectors=" << s.min_sectors
      << " points=" << map.size() << " hash=" << hex16(hash_points(map));
    return k.str();
  }

  std::string encode() const {
    std::ostringstream out;
    write_pod(out, static_cast<std::uint32_t>(settings_.rings));
    write_pod(out, static_cast<std::uint32_t>(settings_.sectors));
    write_pod(out, static_cast<std::uint64_t>(places_.size()));
    write_pods(out, places_);
    write_pods(out, descriptors_);
    write_pods(out, keys_);
    return out.str();
  }

  /// The places from a cache payload; false (and nothing changed) when it does not decode.
  bool decode(const std::string& payload) {
    std::istringstream in(payload);
    std::uint32_t rings = 0, sectors = 0;
    std::uint64_t n = 0;
    if (!read_pod(in, rings) || !read_pod(in, sectors) || rings != static_cast<std::uint32_t>(settings_.rings) ||
        sectors != static_cast<std::uint32_t>(settings_.sectors) || !read_pod(in, n) || n == 0 || n > payload.size()) {
      return false;
    }
    std::vector<Place> places;
    std::vector<float> descriptors, keys;
    if (!read_pods(in, n, places) || !read_pods(in, n * cells(), descriptors) ||
        !read_pods(in, n * static_cast<std::size_t>(rings), keys)) {
      return false;
    }
    if (in.peek() != std::char_traits<char>::eof()) return false;
    for (const Place& p : places) {
      if (!std::isfinite(p.xyz[0]) || !std::isfinite(p.xyz[1]) || !std::isfinite(p.xyz[2])) return false;
    }
    for (float v : descriptors) {
      if (!std::isfinite(v) || v < 0.0f) return false;
    }
    for (float v : keys) {
      if (!std::isfinite(v) || v < 0.0f) return false;
    }
    places_ = std::move(places);
    descriptors_ = std::move(descriptors);
    keys_ = std::move(keys);
    return true;
  }

  ScanContextSettings settings_;
  int num_threads_ = 1;
  std::vector<Place> places_;
  std::vector<float> descriptors_;  ///< per place, rings x sectors (ring-major)
  std::vector<float> keys_;         ///< per place, rings
  PointGrid map_grid_;
  bool ready_ = false;
};

}  // namespace
}  // namespace tether::global

TETHER_MODULE(tether::GlobalLocalizer, tether::global::ScanContext, "scan_context", "0.1.0",
              "4-DoF place recognition: Scan Context descriptors of map places, ring-key candidates, column-shift yaw")
