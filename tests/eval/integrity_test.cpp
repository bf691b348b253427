// Integrity: the statuses a run gave, held against its errors.
#include <tether/engine/eval.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace tether {
namespace {

using S = TrackingStatus;

// 10 Hz; the error ramps from 0 to 4 m over 0..20 s, then is back at 0.1 m from 25 s.
struct Trace {
  std::vector<double> stamps, errors;
  std::vector<TrackingStatus> statuses;
  void add(double t, double e, TrackingStatus s) {
    stamps.push_back(t);
    errors.push_back(e);
    statuses.push_back(s);
  }
};

Trace ramp(double lost_from_s) {
  Trace run;
  for (int i = 0; i < 300; ++i) {
    const double t = 0.1 * i;
    const double e = t < 20.0 ? 0.2 * t : (t < 25.0 ? 4.0 : 0.1);
    TrackingStatus s = t < 3.0 ? S::kTrackingOnMap : S::kDegraded;
    if (t >= lost_from_s && t < 25.0) s = S::kLost;
    run.add(t, e, s);
  }
  return run;
}

TEST(Integrity, AnExcursionFlaggedInTimeBreaksNoPromise) {
  const Trace run = ramp(11.0);  // the error passes 2 m at 10 s: lost 1 s later
  const IntegrityReport r = evaluate_integrity(run.stamps, run.errors, run.statuses);
  EXPECT_EQ(r.on_map_violations, 0u);
  EXPECT_EQ(r.unflagged_frames, 0u);
  ASSERT_EQ(r.excursions.size(), 1u);
  EXPECT_NEAR(r.excursions[0].start_s, 10.1, 1e-9);
  EXPECT_NEAR(r.excursions[0].lost_s, 11.0, 1e-9);
  EXPECT_NEAR(r.excursions[0].end_s, 25.0, 1e-9);
  EXPECT_NEAR(r.excursions[0].peak_error_m, 4.0, 1e-9);
  EXPECT_NEAR(r.time_beyond_s, 14.9, 1e-6);
  // Buckets [0, 0.3), [0.3, 1), [1, 2), [2, inf): every frame counted once.
  std::size_t total = 0;
  for (const auto& [status, row] : r.counts) {
    ASSERT_EQ(row.size(), 4u);
    for (std::size_t n : row) total += n;
  }
  EXPECT_EQ(total, run.stamps.size());
  EXPECT_EQ(r.counts.at("lost")[0], 0u);
  EXPECT_GT(r.counts.at("lost")[3], 100u);
}

TEST(Integrity, LateOrMissingLostLabelsAreCounted) {
  {
    const Trace run = ramp(15.0);  // 5 s after passing 2 m: frames 13.2 .. 14.9 s are unflagged
    const IntegrityReport r = evaluate_integrity(run.stamps, run.errors, run.statuses);
    EXPECT_EQ(r.unflagged_frames, 18u);
  }
  {
    const Trace run = ramp(1e9);  // never lost
    const IntegrityReport r = evaluate_integrity(run.stamps, run.errors, run.statuses);
    ASSERT_EQ(r.excursions.size(), 1u);
    EXPECT_TRUE(std::isnan(r.excursions[0].lost_s));
    EXPECT_EQ(r.unflagged_frames, 118u);  // 13.2 .. 24.9 s
  }
  {
    const Trace run = ramp(6.0);  // lost before the error passed 2 m: counts for the excursion
    const IntegrityReport r = evaluate_integrity(run.stamps, run.errors, run.statuses);
    EXPECT_NEAR(r.excursions[0].lost_s, 6.0, 1e-9);
    EXPECT_EQ(r.unflagged_frames, 0u);
  }
}

TEST(Integrity, OnMapFarFromTheTruthIsABrokenPromise) {
  Trace run;
  for (int i = 0; i < 50; ++i) run.add(0.1 * i, i < 25 ? 0.05 : 1.5, S::kTrackingOnMap);
  const IntegrityReport r = evaluate_integrity(run.stamps, run.errors, run.statuses);
  EXPECT_EQ(r.on_map_violations, 25u);
  EXPECT_TRUE(r.excursions.empty());
  EXPECT_EQ(r.counts.at("tracking_on_map")[0], 25u);
  EXPECT_EQ(r.counts.at("tracking_on_map")[2], 25u);
  EXPECT_NE(format_integrity_json(r).find("\"on_map_violations\": 25"), std::string::npos);
}

}  // namespace
}  // namespace tether
