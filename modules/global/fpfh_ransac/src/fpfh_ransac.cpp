// global/fpfh_ransac: 6-DoF global localization by FPFH descriptors and a robust estimator, the
// feature-based alternative to branch-and-bound (as in hdl_global_localization's FPFH + RANSAC):
//  - the map, voxel-downsampled, gets normals and, at one keypoint per keypoint voxel, FPFH
//    descriptors (Rusu et al., ICRA 2009); all of it is cached next to the map;
//  - a scan gets the same; each scan descriptor is matched to its `correspondences` nearest map
//    descriptors (those near the hint only, when there is one);
//  - a RANSAC in the manner of Buch et al.'s "prerejective" estimator (PCL's
//    SampleConsensusPrerejective): three correspondences, each picked at random among a scan
//    keypoint's candidates, are rejected early unless their edges agree in length (`similarity`),
//    then the rigid transform of the three (Kabsch) is scored by the correspondences it agrees
//    with. Unlike PCL's it keeps the best distinct candidates, not one, and draws each iteration's
//    samples from a generator seeded by (seed, iteration): the result does not depend on the
//    thread count or on scheduling;
//  - the best candidates are refined by point-to-plane ICP against the map and ranked by the
//    fraction of scan points they put within `inlier_distance` of it.
// Nothing here assumes a gravity-aligned scan: roll and pitch are estimated with the rest.
#include "describe.hpp"
#include "features.hpp"
#include "pyramid_cache.hpp"
#include "voxel_downsample.hpp"

#include <tether/cache_file.hpp>
#include <tether/global_localizer.hpp>
#include <tether/settings_table.hpp>

#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>
#include <thread>

namespace tether::global {
namespace {

using fpfh::Described;
using fpfh::Descriptor;
using fpfh::Points;
using fpfh::describe;
using fpfh::thickness;
using fpfh::usable;

/// Parameters of global/fpfh_ransac.
struct FpfhSettings {
  double map_voxel = 0.3;           ///< [m] the map is downsampled to one point per voxel
  double scan_voxel = 0.3;          ///< [m] the scan too
  double map_keypoint_voxel = 0.0;  ///< [m] one map descriptor per voxel of this edge; 0: one per map point
  double keypoint_voxel = 0.6;      ///< [m] one scan descriptor per voxel of this edge
  double normal_radius = 0.75;      ///< [m]
  double feature_radius = 1.5;      ///< [m] of the FPFH descriptor
  int max_scan_keypoints = 1500;
  int correspondences = 6;       ///< nearest map descriptors per scan descriptor (correspondence randomness)
  int iterations = 1000000;      ///< cheap: most samples are rejected on their edge lengths
  double min_variation = 0.02;   ///< keypoints need this surface variation at feature_radius (planes have ~0)
  double similarity = 0.9;       ///< edge length ratio of a sample's two triangles, at least
  double inlier_distance = 0.4;  ///< [m] consensus and overlap distance
  double inlier_fraction = 0.3;  ///< hypotheses keep at least this fraction of the scan within inlier_distance
  double min_thickness = 0.1;    ///< [m] a scan thinner than this (its smallest principal spread) is a plane: no hypotheses
  double max_tilt_deg = 45.0;    ///< [deg] hypotheses tilt the scan's z axis at most this much
  int candidates = 24;           ///< distinct RANSAC candidates refined
  int max_hypotheses = 8;        ///< at most this many returned (and no more than asked)
  int refine_iterations = 15;    ///< point-to-plane ICP iterations per candidate
  double nms_distance = 1.0;     ///< [m] hypotheses closer than this...
  double nms_angle_deg = 10.0;   ///< [deg] ...and closer in rotation are one
  int min_keypoints = 20;        ///< fewer scan descriptors: no hypotheses
  int dof = 6;                   ///< 6: samples of three correspondences; 4: of two (gravity-aligned scans)
  int seed = 1;                  ///< of the sampling
  int threads = 0;               ///< 0: the host's thread count
};

// ----------------------------------------------------------------------------------- RANSAC

/// splitmix64: the generator of one iteration, seeded by (seed, iteration).
struct SplitMix {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(next() % n); }
};

struct Candidate {
  int consensus = 0;
  std::size_t iteration = 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  ///< T_map_scan
};

double rotation_angle(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

bool same_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double distance, double angle) {
  return (a.translation() - b.translation()).norm() < distance && rotation_angle(a.linear().transpose() * b.linear()) < angle;
}

Eigen::Matrix3d orthonormal(const Eigen::Matrix3d& R) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d out = svd.matrixU() * svd.matrixV().transpose();
  if (out.determinant() < 0.0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1.0;
    out = U * svd.matrixV().transpose();
  }
  return out;
}

class FpfhRansac final : public GlobalLocalizer {
 public:
  static const SettingsTable<FpfhSettings>& settings_table() {
    using S = FpfhSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("map_voxel", "m", "voxel edge of the map's downsampling", &S::map_voxel).range(0.02, 5.0);
      t.add("scan_voxel", "m", "voxel edge of the scan's downsampling", &S::scan_voxel).range(0.02, 5.0);
      t.add("map_keypoint_voxel", "m", "one map FPFH descriptor per voxel of this edge; 0 = one per downsampled map point",
            &S::map_keypoint_voxel)
          .range(0.0, 20.0);
      t.add("keypoint_voxel", "m", "one scan FPFH descriptor per voxel of this edge", &S::keypoint_voxel).range(0.02, 20.0);
      t.add("normal_radius", "m", "neighbourhood of a surface normal", &S::normal_radius).range(0.05, 20.0);
      t.add("feature_radius", "m", "neighbourhood of an FPFH descriptor", &S::feature_radius).range(0.05, 50.0);
      t.add("max_scan_keypoints", "", "scan descriptors at most (regular stride)", &S::max_scan_keypoints).range(10, 100000);
      t.add("correspondences", "", "nearest map descriptors per scan descriptor (correspondence randomness)", &S::correspondences)
          .range(1, 50);
      t.add("iterations", "", "RANSAC iterations", &S::iterations).range(1, 100000000);
      t.add("min_variation", "", "keypoints need this surface variation at feature_radius (0 on a plane, 1/3 at most)",
            &S::min_variation)
          .range(0.0, 0.34);
      t.add("similarity", "", "a sample's edges in the scan and in the map agree in length to this ratio", &S::similarity)
          .range(0.0, 1.0);
      t.add("inlier_distance", "m", "a scan point within this of the map agrees (consensus, overlap)", &S::inlier_distance)
          .range(0.01, 10.0);
      t.add("inlier_fraction", "", "hypotheses keep at least this fraction of the scan within inlier_distance",
            &S::inlier_fraction)
          .range(0.0, 1.0);
      t.add("min_thickness", "m", "a scan thinner than this (smallest principal spread) is a plane: no hypotheses",
            &S::min_thickness)
          .range(0.0, 10.0);
      t.add("max_tilt", "deg", "hypotheses turn the scan's z axis at most this far from the map's", &S::max_tilt_deg)
          .range(0.0, 180.0);
      t.add("candidates", "", "distinct RANSAC candidates refined by ICP", &S::candidates).range(1, 1000);
      t.add("max_hypotheses", "", "hypotheses returned at most (and no more than the engine asks)", &S::max_hypotheses)
          .range(1, 1000);
      t.add("refine_iterations", "", "point-to-plane ICP iterations per candidate (0: none)", &S::refine_iterations)
          .range(0, 200);
      t.add("nms.distance", "m", "hypotheses closer than this...", &S::nms_distance).range(0.0, 1000.0);
      t.add("nms.angle", "deg", "...and closer in rotation are one (the better is kept)", &S::nms_angle_deg).range(0.0, 180.0);
      t.add("min_keypoints", "", "fewer scan descriptors than this: no hypotheses", &S::min_keypoints).range(3, 100000);
      t.add("dof", "",
            "6: RANSAC samples three correspondences (any tilt); 4: two, for gravity-aligned scans (x, y, z, yaw; "
            "ICP still refines roll and pitch)",
            &S::dof)
          .range(4, 6);
      t.add("seed", "", "of the RANSAC sampling (same seed, same result, whatever the thread count)", &S::seed)
          .range(0, 2147483647);
      t.add("threads", "", "threads for descriptors and RANSAC; 0 = the pipeline's", &S::threads).range(0, 256);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    FpfhSettings s;
    if (Status read = settings_table().read(params, s); !read) return read;
    if (s.feature_radius < s.normal_radius) {
      return Status::error(Status::Code::kInvalidArgument,
                           params["feature_radius"].location().to_string() + ": feature_radius must not be below normal_radius");
    }
    if (s.dof != 4 && s.dof != 6)
      return Status::error(Status::Code::kInvalidArgument, params["dof"].location().to_string() + ": dof must be 4 or 6");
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
    if (finite.empty()) return Status::error(Status::Code::kInsufficientData, "fpfh_ransac: the map has no (finite) points");
    const std::string key = cache_key(map);
    std::string file;
    bool loaded = false;
    if (!cache_path.empty()) {
      file = cache_file_name(cache_path, "fpfh_ransac", key);
      auto read = read_cache_file(file, kMagic, key);
      if (read && decode(*read)) {
        loaded = true;
        spdlog::info("fpfh_ransac: map descriptors loaded from {}", file);
      } else if (!read && read.status().code() != Status::Code::kNotFound) {
        spdlog::warn("fpfh_ransac: cache {} not used ({}); rebuilding", file, read.status().message());
      } else if (read) {
        spdlog::warn("fpfh_ransac: cache {} not used (bad payload); rebuilding", file);
      }
    }
    if (!loaded) {
      const auto t = std::chrono::steady_clock::now();
      const Points down = voxel_downsample(finite, settings_.map_voxel);
      spdlog::debug("fpfh_ransac: map downsampled to {} points in {:.0f} ms", down.size(),
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count());
      map_ = describe(down, settings_.map_keypoint_voxel, 0, settings_.min_variation, features());
      if (!file.empty()) {
        const Status saved = write_cache_file(file, kMagic, key, encode());
        if (!saved) spdlog::warn("fpfh_ransac: map cache not written: {}", saved.message());
      }
    }
    if (map_.descriptors.size() < 3) {
      return Status::error(Status::Code::kInsufficientData, "fpfh_ransac: the map gave " +
                                                                std::to_string(map_.descriptors.size()) +
                                                                " FPFH descriptors (too flat or too sparse for feature_radius)");
    }
    map_points_.build(map_.points);
    descriptors_.build(map_.descriptors);
    ready_ = true;
    spdlog::info("fpfh_ransac: {} map points, {} descriptors, {} in {:.0f} ms", map_.points.size(), map_.descriptors.size(),
                 loaded ? "loaded" : "built",
                 std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    return Status::ok();
  }

  Status localize(const PointCloud& scan, const GlobalSearchHint& hint, std::size_t max_hypotheses,
                  std::vector<PoseHypothesis>& ranked) override {
    ranked.clear();
    if (!ready_) return Status::error(Status::Code::kInvalidArgument, "fpfh_ransac: localize() before a successful set_map()");
    if (scan.empty()) return Status::error(Status::Code::kInsufficientData, "fpfh_ransac: the scan has no points");
    if (max_hypotheses == 0) return Status::ok();
    const FpfhSettings& s = settings_;
    const auto t0 = std::chrono::steady_clock::now();
    const Points down = voxel_downsample(scan.points, s.scan_voxel);
    if (down.size() < 3 || thickness(down) < s.min_thickness) {
      spdlog::debug("fpfh_ransac: the scan is a plane (or empty) at {} m: no hypotheses", s.min_thickness);
      return Status::ok();
    }
    const Described sd =
        describe(down, s.keypoint_voxel, static_cast<std::size_t>(s.max_scan_keypoints), s.min_variation, features());
    if (sd.descriptors.size() < static_cast<std::size_t>(s.min_keypoints)) {
      spdlog::debug("fpfh_ransac: {} scan descriptors (< {}): no hypotheses", sd.descriptors.size(), s.min_keypoints);
      return Status::ok();
    }

    // The map descriptors searched: all, or those a scan at the hint can see.
    const bool hinted = hint.has_position && hint.radius > 0.0;
    fpfh::DescriptorIndex local;
    const fpfh::DescriptorIndex* index = &descriptors_;
    if (hinted) {
      double reach = 0.0;
      for (const Eigen::Vector3f& p : sd.keypoints) reach = std::max(reach, static_cast<double>(p.head<2>().norm()));
      std::vector<int> subset;
      for (std::size_t i = 0; i < map_.keypoints.size(); ++i) {
        if ((map_.keypoints[i].head<2>().cast<double>() - hint.position.head<2>()).norm() <= hint.radius + reach) {
          subset.push_back(static_cast<int>(i));
        }
      }
      if (subset.size() < 3) return Status::ok();
      local.build(map_.descriptors, &subset);
      index = &local;
    }
    std::vector<std::vector<int>> matches(sd.descriptors.size());
    for (std::size_t j = 0; j < sd.descriptors.size(); ++j) index->knn(sd.descriptors[j], s.correspondences, matches[j]);

    const auto t1 = std::chrono::steady_clock::now();
    std::vector<Candidate> candidates = ransac(sd.keypoints, matches);
    const auto t2 = std::chrono::steady_clock::now();
    // Refined, scored, the hint's circle enforced, near-duplicates merged.
    Points probe;
    const std::size_t max_probe = 1000;
    for (std::size_t i = 0; i < std::min(max_probe, down.size()); ++i)
      probe.push_back(down[i * down.size() / std::min(max_probe, down.size())]);
    struct Scored {
      Eigen::Isometry3d T;
      double overlap;
      double score;
    };
    // Each candidate on its own (threads share nothing but the read-only map): deterministic.
    std::vector<Scored> refined(candidates.size(), Scored{Eigen::Isometry3d::Identity(), -1.0, -1.0});
    const auto refine_some = [&](std::size_t first, std::size_t step) {
      for (std::size_t i = first; i < candidates.size(); i += step) {
        const Eigen::Isometry3d T = refine(probe, candidates[i].T);
        if (hinted && (T.translation().head<2>() - hint.position.head<2>()).norm() > hint.radius) continue;
        if (tilt(T) > s.max_tilt_deg * M_PI / 180.0) continue;
        Scored r{T, 0.0, 0.0};
        fit(probe, T, r.overlap, r.score);
        refined[i] = r;
      }
    };
    const std::size_t workers = std::max<std::size_t>(1, std::min<std::size_t>(num_threads_, candidates.size()));
    std::vector<std::thread> pool;
    for (std::size_t t = 1; t < workers; ++t) pool.emplace_back(refine_some, t, workers);
    refine_some(0, workers);
    for (std::thread& th : pool) th.join();
    std::vector<Scored> scored;
    for (const Scored& r : refined) {
      if (r.overlap >= s.inlier_fraction) scored.push_back(r);
    }
    std::stable_sort(scored.begin(), scored.end(), [](const Scored& a, const Scored& b) { return a.score > b.score; });
    const std::size_t limit = std::min<std::size_t>(max_hypotheses, static_cast<std::size_t>(s.max_hypotheses));
    for (const Scored& c : scored) {
      if (ranked.size() >= limit) break;
      bool duplicate = false;
      for (const PoseHypothesis& h : ranked) duplicate = duplicate || same_pose(h.T_world_imu, c.T, s.nms_distance, nms_angle());
      if (duplicate) continue;
      PoseHypothesis h;
      h.T_world_imu = c.T;
      h.score = c.score;
      h.overlap = c.overlap;
      ranked.push_back(h);
    }
    const auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    spdlog::debug(
        "fpfh_ransac: {} scan points, {} descriptors, {} candidates (best consensus {}), {} hypotheses (best overlap {:.3f}); "
        "descriptors {:.0f} ms, RANSAC {:.0f} ms, refinement {:.0f} ms",
        down.size(), sd.descriptors.size(), candidates.size(), candidates.empty() ? 0 : candidates.front().consensus,
        ranked.size(), ranked.empty() ? 0.0 : ranked.front().overlap, ms(t0, t1), ms(t1, t2),
        ms(t2, std::chrono::steady_clock::now()));
    return Status::ok();
  }

 private:
  static constexpr char kMagic[8] = {'T', 'F', 'P', 'F', 'H', 'M', 'P', '1'};

  fpfh::FeatureSettings features() const {
    fpfh::FeatureSettings f;
    f.normal_radius = settings_.normal_radius;
    f.feature_radius = settings_.feature_radius;
    f.num_threads = num_threads_;
    return f;
  }

  double nms_angle() const { return settings_.nms_angle_deg * M_PI / 180.0; }

  static double tilt(const Eigen::Isometry3d& T) {
    return std::acos(std::clamp(T.linear()(2, 2), -1.0, 1.0));  // angle between the scan's z and the map's
  }

  /// The distinct best candidates of `iterations` samples.
  std::vector<Candidate> ransac(const Points& scan, const std::vector<std::vector<int>>& matches) const {
    const FpfhSettings& s = settings_;
    std::vector<int> usable_scan;
    for (std::size_t j = 0; j < matches.size(); ++j) {
      if (!matches[j].empty()) usable_scan.push_back(static_cast<int>(j));
    }
    if (usable_scan.size() < 3) return {};
    const double min_edge = 3.0 * s.keypoint_voxel;
    const float inlier2 = static_cast<float>(s.inlier_distance * s.inlier_distance);
    const double max_tilt = s.max_tilt_deg * M_PI / 180.0;
    const std::size_t iterations = static_cast<std::size_t>(s.iterations);
    const bool yaw_only = s.dof == 4;
    const int min_consensus = std::max<int>(4, static_cast<int>(0.02 * static_cast<double>(usable_scan.size())));
    const auto run = [&](std::size_t from, std::size_t to, std::vector<Candidate>& out) {
      for (std::size_t it = from; it < to; ++it) {
        SplitMix rng{static_cast<std::uint64_t>(s.seed) * 0x100000001b3ull ^ (it * 0x9e3779b97f4a7c15ull)};
        const int n = yaw_only ? 2 : 3;  // a sample: two correspondences fix x, y, z, yaw; three all six
        int js[3];
        Eigen::Matrix3d src, dst;
        bool ok = true;
        for (int a = 0; a < n && ok; ++a) {
          js[a] = usable_scan[rng.below(usable_scan.size())];
          for (int b = 0; b < a; ++b) ok = ok && js[b] != js[a];
          if (!ok) break;
          const std::vector<int>& m = matches[static_cast<std::size_t>(js[a])];
          src.col(a) = scan[static_cast<std::size_t>(js[a])].cast<double>();
          dst.col(a) = map_.keypoints[static_cast<std::size_t>(m[rng.below(m.size())])].cast<double>();
        }
        if (!ok) continue;
        // Prerejection: edges long enough and of the same length in both triangles.
        for (int a = 0; a < (n == 2 ? 1 : 3) && ok; ++a) {
          const int b = (a + 1) % n;
          const double ls = (src.col(a) - src.col(b)).norm(), lm = (dst.col(a) - dst.col(b)).norm();
          ok = ls >= min_edge && std::min(ls, lm) >= s.similarity * std::max(ls, lm);
        }
        if (!ok) continue;
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        if (yaw_only) {
          // Gravity-aligned: the edge rises as much in both, and its horizontal part gives the yaw.
          const Eigen::Vector3d es = src.col(1) - src.col(0), em = dst.col(1) - dst.col(0);
          if (std::abs(es.z() - em.z()) > s.inlier_distance || es.head<2>().norm() < 0.5 * min_edge) continue;
          const double yaw = std::atan2(em.y(), em.x()) - std::atan2(es.y(), es.x());
          T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
          T.translation() = 0.5 * (dst.col(0) + dst.col(1)) - T.linear() * 0.5 * (src.col(0) + src.col(1));
        } else {
          const Eigen::Matrix4d M = Eigen::umeyama(src, dst, false);
          T.linear() = M.topLeftCorner<3, 3>();
          T.translation() = M.topRightCorner<3, 1>();
          if (std::acos(std::clamp(T.linear()(2, 2), -1.0, 1.0)) > max_tilt) continue;
        }
        const Eigen::Isometry3f Tf = T.cast<float>();
        int consensus = 0;
        for (int j : usable_scan) {
          const Eigen::Vector3f p = Tf * scan[static_cast<std::size_t>(j)];
          for (int m : matches[static_cast<std::size_t>(j)]) {
            if ((map_.keypoints[static_cast<std::size_t>(m)] - p).squaredNorm() < inlier2) {
              ++consensus;
              break;
            }
          }
        }
        if (consensus >= min_consensus) out.push_back({consensus, it, T});
      }
    };
    const std::size_t threads = std::min<std::size_t>(static_cast<std::size_t>(num_threads_), iterations);
    std::vector<std::vector<Candidate>> found(threads);
    std::vector<std::thread> pool;
    for (std::size_t t = 1; t < threads; ++t) {
      pool.emplace_back(run, t * iterations / threads, (t + 1) * iterations / threads, std::ref(found[t]));
    }
    run(0, iterations / threads, found[0]);
    for (std::thread& th : pool) th.join();
    std::vector<Candidate> all;
    for (auto& f : found) all.insert(all.end(), f.begin(), f.end());
    std::sort(all.begin(), all.end(), [](const Candidate& a, const Candidate& b) {
      return a.consensus != b.consensus ? a.consensus > b.consensus : a.iteration < b.iteration;
    });
    std::vector<Candidate> distinct;
    for (const Candidate& c : all) {
      if (distinct.size() >= static_cast<std::size_t>(s.candidates)) break;
      bool duplicate = false;
      for (const Candidate& d : distinct) duplicate = duplicate || same_pose(d.T, c.T, s.nms_distance, nms_angle());
      if (!duplicate) distinct.push_back(c);
    }
    return distinct;
  }

  /// Point-to-plane ICP of `probe` against the map from `T` (T_map_scan), the correspondence
  /// distance shrinking from twice inlier_distance to half of it.
  Eigen::Isometry3d refine(const Points& probe, Eigen::Isometry3d T) const {
    const int n = settings_.refine_iterations;
    for (int it = 0; it < n; ++it) {
      const double f = n > 1 ? static_cast<double>(it) / (n - 1) : 1.0;
      const float max_d = static_cast<float>(settings_.inlier_distance * (2.0 - 1.5 * f));
      Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      int used = 0;
      for (const Eigen::Vector3f& q : probe) {
        const Eigen::Vector3d p = T * q.cast<double>();
        float d2 = 0.0f;
        const int k = map_points_.nearest(p.cast<float>(), max_d, d2);
        if (k < 0) continue;
        const Eigen::Vector3d nrm = map_.normals[static_cast<std::size_t>(k)].cast<double>();
        const double r = nrm.dot(p - map_.points[static_cast<std::size_t>(k)].cast<double>());
        Eigen::Matrix<double, 6, 1> J;
        J.head<3>() = p.cross(nrm);  // d r / d omega (left perturbation)
        J.tail<3>() = nrm;
        H += J * J.transpose();
        g += J * r;
        ++used;
      }
      if (used < 6) break;
      const Eigen::Matrix<double, 6, 1> dx = -(H + 1e-6 * Eigen::Matrix<double, 6, 6>::Identity()).ldlt().solve(g);
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      const double angle = dx.head<3>().norm();
      if (angle > 1e-12) step.linear() = Eigen::AngleAxisd(angle, dx.head<3>() / angle).toRotationMatrix();
      step.translation() = dx.tail<3>();
      T = step * T;
      T.linear() = orthonormal(T.linear());
      if (dx.norm() < 1e-5) break;
    }
    return T;
  }

  /// Moved by T, the fraction of `probe` within inlier_distance of a map point (`overlap`) and
  /// the fraction also within a quarter of it of that point's tangent plane (`score`: sharper,
  /// it tells a room from its look-alike where both keep every point near some wall).
  void fit(const Points& probe, const Eigen::Isometry3d& T, double& overlap, double& score) const {
    overlap = score = 0.0;
    if (probe.empty()) return;
    const Eigen::Isometry3f Tf = T.cast<float>();
    const float max_d = static_cast<float>(settings_.inlier_distance);
    const float plane_d = 0.25f * max_d;
    std::size_t hits = 0, tight = 0;
    float d2 = 0.0f;
    for (const Eigen::Vector3f& q : probe) {
      const Eigen::Vector3f p = Tf * q;
      const int k = map_points_.nearest(p, max_d, d2);
      if (k < 0) continue;
      ++hits;
      const std::size_t ks = static_cast<std::size_t>(k);
      tight += std::abs(map_.normals[ks].dot(p - map_.points[ks])) < plane_d ? 1 : 0;
    }
    overlap = static_cast<double>(hits) / static_cast<double>(probe.size());
    score = static_cast<double>(tight) / static_cast<double>(probe.size());
  }

  std::string cache_key(const PointCloud& map) const {
    std::ostringstream k;
    k.precision(17);
    const FpfhSettings& s = settings_;
    k << "fpfh_ransac/1 map_voxel=" << s.map_voxel << " map_keypoint_voxel=" << s.map_keypoint_voxel
      << " normal_radius=" << s.normal_radius << " feature_radius=" << s.feature_radius << " min_variation=" << s.min_variation
      << " points=" << map.size() << " hash=" << hex16(hash_points(map));
    return k.str();
  }

  using Xyz = std::array<float, 3>;

  static std::vector<Xyz> to_xyz(const Points& points) {
    std::vector<Xyz> out(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) out[i] = {points[i].x(), points[i].y(), points[i].z()};
    return out;
  }

  static bool read_points(std::istream& in, std::size_t n, Points& points) {
    std::vector<Xyz> xyz;
    if (!read_pods(in, n, xyz)) return false;
    points.resize(n);
    for (std::size_t i = 0; i < n; ++i) points[i] = Eigen::Vector3f(xyz[i][0], xyz[i][1], xyz[i][2]);
    return true;
  }

  std::string encode() const {
    std::ostringstream out;
    write_pod(out, static_cast<std::uint64_t>(map_.points.size()));
    write_pods(out, to_xyz(map_.points));
    write_pods(out, to_xyz(map_.normals));
    write_pod(out, static_cast<std::uint64_t>(map_.keypoints.size()));
    write_pods(out, to_xyz(map_.keypoints));
    write_pods(out, map_.descriptors);
    return out.str();
  }

  /// The map from a cache payload; false (and nothing changed) when it does not decode.
  bool decode(const std::string& payload) {
    std::istringstream in(payload);
    Described d;
    std::uint64_t n = 0, m = 0;
    if (!read_pod(in, n) || n > payload.size() || !read_points(in, n, d.points) || !read_points(in, n, d.normals)) return false;
    if (!read_pod(in, m) || m > payload.size() || !read_points(in, m, d.keypoints) || !read_pods(in, m, d.descriptors)) {
      return false;
    }
    if (in.peek() != std::char_traits<char>::eof()) return false;
    for (const Eigen::Vector3f& p : d.points) {
      if (!p.allFinite()) return false;
    }
    for (const Descriptor& x : d.descriptors) {
      if (!usable(x)) return false;
    }
    map_ = std::move(d);
    return true;
  }

  FpfhSettings settings_;
  int num_threads_ = 1;
  Described map_;
  fpfh::PointIndex map_points_;
  fpfh::DescriptorIndex descriptors_;
  bool ready_ = false;
};

}  // namespace
}  // namespace tether::global

TETHER_MODULE(tether::GlobalLocalizer, tether::global::FpfhRansac, "fpfh_ransac", "0.1.0",
              "6-DoF: FPFH descriptors of map and scan, prerejective RANSAC, point-to-plane ICP (PCL)")
