// preprocess/deskew: moves every point of a sweep to the frame's reference time with the motion
// prediction that the pipeline offers (PreprocessContext::motion), removing the motion
// distortion of a scanning sensor.
//
// What a frame looks like afterwards:
//  - points: x_ref = T_imu(ref)_imu(t_i) x_i, i.e. expressed in the IMU frame at the reference time;
//  - stamp:  the reference time (start: the earliest point time; end: the latest; offset: the
//            incoming stamp + `offset`);
//  - times:  kept, still the firing time of each point, now relative to the new stamp
//            (t_i - reference); the points no longer move with them (a second deskew would move
//            them again);
//  - points whose time is not finite are removed (all channels); when no point has a finite
//    time the frame passes through unchanged.
// It passes through unchanged (one warning per instance) without a motion prediction or without
// per-point time, and before the estimator is initialized when `before_init: skip`.
//
// Coverage: the prediction is asked where it is valid (relative_pose(t, t)); the covered span is
// assumed to be one interval and its ends are found by bisection to 1 us. Points up to
// `max_extrapolation` outside it continue the motion at its end (constant body rate and
// velocity), with a warning; beyond that the frame is refused (kInsufficientData), as it is when
// the prediction fails inside its span (an IMU gap).
//
// Speed: the motion is sampled into a pose table every `time_step` and interpolated per point
// (pose_table.hpp states the approximation error), so the prediction is queried about
// sweep / time_step times per frame, not once per point; `time_step: 0` queries it per point.
// About 0.5 ms per 20k points on one core (tests/bench/deskew); threads only from 100k points.
#include "pose_table.hpp"

#include <tether/log.hpp>
#include <tether/preprocessor.hpp>
#include <tether/settings_table.hpp>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

namespace tether {
namespace {

/// Parameters of preprocess/deskew.
struct DeskewSettings {
  std::string reference = "start";   ///< start | end | offset: the time the points are moved to
  double offset = 0.0;               ///< [s] reference = incoming stamp + offset (reference: offset)
  double max_extrapolation = 0.02;   ///< [s] points this far outside the prediction's span continue its end motion
  std::string before_init = "gyro";  ///< gyro | skip: without a state estimate, deskew rotation only or pass through
  double time_step = 1e-4;           ///< [s] pose table step; 0 = query the prediction for every point
  int num_threads = 1;               ///< threads for the per-point loop
};

// Maximum number of table steps: bounds the work for a sweep with absurd times.
constexpr std::size_t kMaxSteps = 100000;
// The coverage ends are bisected to this resolution [s].
constexpr double kCoverageResolution = 1e-6;
// Below this many points per thread the per-point loop (about 20 ns a point) is not worth waking
// threads, least of all on a loaded machine.
constexpr std::size_t kMinPointsPerThread = 50000;

std::string seconds(double t, int digits = 6) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, t);
  return buf;
}

class Deskew : public Preprocessor {
 public:
  static const SettingsTable<DeskewSettings>& settings_table() {
    using S = DeskewSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add_enum("reference", {"start", "end", "offset"},
                 "time the points are moved to: earliest point, latest point, or stamp + offset", &S::reference);
      t.add("offset", "s", "reference time relative to the incoming stamp (reference: offset)", &S::offset).range(-1.0, 1.0);
      t.add("max_extrapolation", "s",
            "points this far outside the motion prediction continue its end motion (warned); farther refuses the frame",
            &S::max_extrapolation)
          .range(0.0, 1.0);
      t.add_enum("before_init", {"gyro", "skip"},
                 "without a state estimate (gyro-only prediction): deskew rotation only, or pass through", &S::before_init);
      t.add("time_step", "s", "pose table step, interpolated per point; 0 = exact query per point", &S::time_step)
          .range(0.0, 0.01);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    s_.num_threads = std::max(1, context.num_threads);
    name_ = context.instance_name.empty() ? "deskew" : context.instance_name;
    return Status::ok();
  }

  // Asks the pipeline for a motion prediction: it then holds each scan until the IMU covers it.
  bool uses_motion() const override { return true; }

  Status process(PointCloud& cloud, const PreprocessContext& context) override {
    if (cloud.empty()) return Status::ok();
    if (!cloud.consistent()) {
      return Status::error(Status::Code::kInvalidArgument, name_ + ": the cloud's channels differ in length");
    }
    const MotionPrediction* motion = context.motion;
    if (motion == nullptr) {
      warn_once(warned_no_motion_, "no motion prediction: frames pass through without deskewing");
      return Status::ok();
    }
    if (!cloud.has_times()) {
      warn_once(warned_no_times_, "the scan has no per-point time: frames pass through without deskewing");
      return Status::ok();
    }
    const bool rotation_only = !motion->has_state();
    if (rotation_only && s_.before_init == "skip") {
      if (!noted_skip_) spdlog::info("{}: no state estimate yet: frames pass through (before_init: skip)", name_);
      noted_skip_ = true;
      return Status::ok();
    }
    if (!std::isfinite(cloud.stamp)) {
      return Status::error(Status::Code::kInvalidArgument, name_ + ": the frame stamp is not finite");
    }

    // The sweep's span, relative to the incoming stamp.
    double t_min = std::numeric_limits<double>::infinity(), t_max = -t_min;
    std::size_t non_finite = 0;
    for (const float t : cloud.times) {
      if (!std::isfinite(t)) {
        ++non_finite;
        continue;
      }
      t_min = std::min(t_min, static_cast<double>(t));
      t_max = std::max(t_max, static_cast<double>(t));
    }
    if (non_finite == cloud.size()) {
      warn_once(warned_no_times_, "no point has a finite time: frames pass through without deskewing");
      return Status::ok();
    }
    const double stamp = cloud.stamp;
    const double ref = s_.reference == "start" ? t_min : s_.reference == "end" ? t_max : s_.offset;

    // Where the prediction is valid, within what the frame needs.
    const double lo = std::min(t_min, ref), hi = std::max(t_max, ref);
    auto covered = [&](double t) {
      Isometry3 T;
      return motion->relative_pose(stamp + t, stamp + t, T);
    };
    double cb = lo, ce = hi;
    const bool lo_ok = covered(lo), hi_ok = covered(hi);
    if (!lo_ok || !hi_ok) {
      double anchor = std::numeric_limits<double>::quiet_NaN();
      if (lo_ok) anchor = lo;
      if (hi_ok) anchor = hi;
      for (int k = 0; k <= 16 && std::isnan(anchor); ++k) {
        const double t = k == 0 ? ref : lo + (hi - lo) * (k - 0.5) / 16.0;
        if (covered(t)) anchor = t;
      }
      if (std::isnan(anchor)) {
        return Status::error(Status::Code::kInsufficientData, name_ + ": frame at stamp " + seconds(stamp) +
                                                                  ": the motion prediction covers none of the sweep [" +
                                                                  seconds(stamp + lo) + ", " + seconds(stamp + hi) + "] s");
      }
      if (!lo_ok) cb = bisect(covered, lo, anchor);
      if (!hi_ok) ce = bisect(covered, hi, anchor);
    }
    const double before = cb - lo, after = hi - ce;
    if (before > s_.max_extrapolation || after > s_.max_extrapolation) {
      return Status::error(Status::Code::kInsufficientData,
                           name_ + ": frame at stamp " + seconds(stamp) + ": the motion prediction covers [" +
                               seconds(stamp + cb) + ", " + seconds(stamp + ce) + "] s of the sweep [" + seconds(stamp + lo) +
                               ", " + seconds(stamp + hi) + "] s: " + seconds(before, 4) + " s uncovered before and " +
                               seconds(after, 4) + " s after, more than max_extrapolation " + seconds(s_.max_extrapolation, 4) +
                               " s");
    }
    if (before > 0.0 || after > 0.0) {
      ++extrapolated_frames_;
      if (extrapolated_frames_ == 1) {
        spdlog::warn(
            "{}: frame at stamp {}: the motion prediction does not cover {} s before and {} s after its span; "
            "those points continue its end motion (warned once; later frames at debug level)",
            name_, seconds(stamp), seconds(before, 4), seconds(after, 4));
      } else {
        spdlog::debug("{}: frame at stamp {}: extrapolated {} s before, {} s after ({} frames so far)", name_, seconds(stamp),
                      seconds(before, 4), seconds(after, 4), extrapolated_frames_);
      }
    }

    // The pose table over the covered part of the sweep, relative to the reference (or, when the
    // reference itself is not covered, to the nearest covered time, then corrected).
    const double ref_c = std::clamp(ref, cb, ce);
    const double step = s_.time_step > 0.0 ? s_.time_step : 1e-3;
    double a = std::clamp(t_min, cb, ce), b = std::clamp(t_max, cb, ce);
    if (b - a < step) {  // a short (or one-instant) sweep still needs the motion's rate to extrapolate
      b = std::min(ce, a + step);
      a = std::max(cb, b - step);
    }
    const std::size_t steps =
        b > a ? std::min(kMaxSteps, std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil((b - a) / step)))) : 1;
    table_.reset(a, (b - a) / static_cast<double>(steps), steps);
    for (std::size_t k = 0; k <= steps; ++k) {
      const double t = k == steps ? b : table_.node_time(k);
      Isometry3 T_ref_t;
      if (!motion->relative_pose(stamp + ref_c, stamp + t, T_ref_t)) {
        return Status::error(Status::Code::kInsufficientData, name_ + ": frame at stamp " + seconds(stamp) +
                                                                  ": the motion prediction has a gap at " + seconds(stamp + t) +
                                                                  " s inside the sweep");
      }
      if (rotation_only) T_ref_t.translation().setZero();
      table_.set(k, T_ref_t);
    }
    table_.finish();
    Isometry3 correction = Isometry3::Identity();  // T_ref_refc
    if (ref_c != ref) {
      correction = table_.pose(ref).inverse();
      table_.premultiply(correction);
    }

    // Every point to the reference; non-finite times are removed.
    const std::size_t n = cloud.size();
    const bool exact = s_.time_step <= 0.0;
    const int threads = n >= 2 * kMinPointsPerThread ? s_.num_threads : 1;
    const Span span{stamp, ref, ref_c, cb, ce, rotation_only};
    std::size_t failed = 0;
    if (threads == 1) {
      failed = exact ? move_points<true>(cloud, 0, n, *motion, correction, span)
                     : move_points<false>(cloud, 0, n, *motion, correction, span);
    } else {
#pragma omp parallel num_threads(threads) reduction(+ : failed)
      {
        const std::size_t chunk =
            (n + static_cast<std::size_t>(omp_get_num_threads()) - 1) / static_cast<std::size_t>(omp_get_num_threads());
        const std::size_t begin = std::min(n, chunk * static_cast<std::size_t>(omp_get_thread_num()));
        const std::size_t end = std::min(n, begin + chunk);
        failed += exact ? move_points<true>(cloud, begin, end, *motion, correction, span)
                        : move_points<false>(cloud, begin, end, *motion, correction, span);
      }
    }
    if (failed > 0) {
      return Status::error(Status::Code::kInsufficientData, name_ + ": frame at stamp " + seconds(stamp) +
                                                                ": the motion prediction failed for " + std::to_string(failed) +
                                                                " points inside its span");
    }
    if (non_finite > 0) {
      remove_non_finite_times(cloud);
      if (!warned_nan_) {
        spdlog::warn("{}: frame at stamp {}: {} points without a finite time removed (warned once)", name_, seconds(stamp),
                     non_finite);
      }
      warned_nan_ = true;
    }
    cloud.stamp = stamp + ref;
    return Status::ok();
  }

 private:
  // The frame's times, relative to the incoming stamp except `stamp` itself.
  struct Span {
    double stamp;   ///< [s] incoming stamp
    double ref;     ///< reference
    double ref_c;   ///< the covered time the prediction is asked relative to
    double cb, ce;  ///< covered part
    bool rotation_only;
  };

  // Moves points [begin, end) to the reference; returns how many exact queries failed.
  template <bool kExact>
  std::size_t move_points(PointCloud& cloud, std::size_t begin, std::size_t end, const MotionPrediction& motion,
                          const Isometry3& correction, const Span& span) const {
    std::size_t failed = 0;
    Eigen::Vector3f* points = cloud.points.data();
    float* times = cloud.times.data();
    for (std::size_t i = begin; i < end; ++i) {
      const float tf = times[i];
      if (!std::isfinite(tf)) continue;
      const double t = static_cast<double>(tf);
      const Vector3 x = points[i].cast<double>();
      Vector3 y;
      if constexpr (kExact) {
        Isometry3 T_refc_t;
        if (t >= span.cb && t <= span.ce && motion.relative_pose(span.stamp + span.ref_c, span.stamp + t, T_refc_t)) {
          if (span.rotation_only) T_refc_t.translation().setZero();
          y = correction * (T_refc_t * x);
        } else {
          if (t >= span.cb && t <= span.ce) ++failed;
          y = table_.apply(t, x);
        }
      } else {
        y = table_.apply(t, x);
      }
      points[i] = y.cast<float>();
      times[i] = static_cast<float>(t - span.ref);
    }
    return failed;
  }

  // The boundary between `out` (not covered) and `in` (covered), on the covered side.
  template <typename Covered>
  static double bisect(const Covered& covered, double out, double in) {
    while (std::abs(in - out) > kCoverageResolution) {
      const double mid = 0.5 * (in + out);
      (covered(mid) ? in : out) = mid;
    }
    return in;
  }

  static void remove_non_finite_times(PointCloud& cloud) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (!std::isfinite(cloud.times[i])) continue;
      if (kept != i) {
        cloud.points[kept] = cloud.points[i];
        cloud.times[kept] = cloud.times[i];
        if (cloud.has_intensities()) cloud.intensities[kept] = cloud.intensities[i];
        if (cloud.has_rings()) cloud.rings[kept] = cloud.rings[i];
      }
      ++kept;
    }
    cloud.points.resize(kept);
    cloud.times.resize(kept);
    if (cloud.has_intensities()) cloud.intensities.resize(kept);
    if (cloud.has_rings()) cloud.rings.resize(kept);
  }

  void warn_once(bool& flag, const char* what) {
    if (!flag) spdlog::warn("{}: {} (warned once)", name_, what);
    flag = true;
  }

  DeskewSettings s_;
  std::string name_ = "deskew";
  deskew::PoseTable table_;
  bool warned_no_motion_ = false, warned_no_times_ = false, warned_nan_ = false, noted_skip_ = false;
  std::size_t extrapolated_frames_ = 0;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Preprocessor, tether::Deskew, "deskew", "0.1.0",
              "moves every point of a sweep to the frame's reference time with the IMU motion prediction")
