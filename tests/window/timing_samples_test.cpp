// TimingSamples: a run's per-frame times, exact for ordinary runs, bounded for a daemon's.
#include "timing_samples.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace tether {
namespace {

TEST(TimingSamples, UpToKExactTheStatisticsAreThoseOfEverySample) {
  std::mt19937 rng(7);
  std::lognormal_distribution<double> ms(std::log(17.0), 0.3);
  TimingSamples samples;
  std::vector<double> all;
  for (std::size_t i = 0; i < TimingSamples::kExact; ++i) {
    all.push_back(ms(rng));
    samples.add(all.back());
  }
  const TimingStats a = samples.stats(), b = TimingStats::of(all);
  EXPECT_EQ(a.median, b.median);
  EXPECT_EQ(a.p95, b.p95);
  EXPECT_EQ(a.p99, b.p99);
  EXPECT_EQ(a.max, b.max);
  EXPECT_DOUBLE_EQ(a.mean, b.mean);
}

// A daemon's week at 10 Hz would be 6 million frames: past kExact the percentiles come from the
// histogram, within its 0.1 % bins, and the mean and maximum stay exact.
TEST(TimingSamples, PastKExactPercentilesStayWithinTheBinWidth) {
  std::mt19937 rng(11);
  std::lognormal_distribution<double> ms(std::log(17.0), 0.4);
  TimingSamples samples;
  std::vector<double> all;
  for (std::size_t i = 0; i < 20 * TimingSamples::kExact; ++i) {
    all.push_back(i % 1000 == 0 ? 0.0 : ms(rng));  // a stage that did nothing now and then
    samples.add(all.back());
  }
  const TimingStats a = samples.stats(), b = TimingStats::of(all);
  EXPECT_EQ(samples.size(), all.size());
  EXPECT_NEAR(a.median, b.median, 1e-3 * b.median);
  EXPECT_NEAR(a.p95, b.p95, 1e-3 * b.p95);
  EXPECT_NEAR(a.p99, b.p99, 1e-3 * b.p99);
  EXPECT_EQ(a.max, b.max);
  EXPECT_NEAR(a.mean, b.mean, 1e-9 * b.mean);
  EXPECT_LE(a.p99, a.max);
}

TEST(TimingSamples, NoSampleIsAllZeroAndANonFiniteOneIsIgnored) {
  TimingSamples samples;
  EXPECT_EQ(samples.stats().median, 0.0);
  samples.add(NAN);
  samples.add(5.0);
  EXPECT_EQ(samples.size(), 1u);
  EXPECT_EQ(samples.stats().median, 5.0);
}

}  // namespace
}  // namespace tether
