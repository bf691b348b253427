#include "timing_samples.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <utility>

namespace tether {

namespace {
const double kLogBinWidth = std::log(1.001);  ///< bins 0.1 % wide
}  // namespace

int TimingSamples::bin_of(double ms) {
  if (!(ms > 0.0)) return INT_MIN;  // zero (a stage that did nothing), and anything not positive
  return static_cast<int>(std::floor(std::log(ms) / kLogBinWidth));
}

double TimingSamples::value_of(int bin) { return bin == INT_MIN ? 0.0 : std::exp((bin + 0.5) * kLogBinWidth); }

void TimingSamples::add(double ms) {
  if (!std::isfinite(ms)) return;
  max_ = count_ == 0 ? ms : std::max(max_, ms);
  sum_ += ms;
  ++count_;
  if (bins_.empty() && exact_.size() < kExact) {
    exact_.push_back(ms);
    return;
  }
  if (!exact_.empty()) {  // past kExact: into the histogram from now on
    for (double s : exact_) add_to_bins(s);
    std::vector<double>().swap(exact_);
  }
  add_to_bins(ms);
}

double TimingSamples::binned_at(std::uint64_t rank) const {
  std::uint64_t seen = 0;
  for (const auto& [bin, n] : bins_) {
    seen += n;
    if (rank < seen) return value_of(bin);
  }
  return value_of(bins_.rbegin()->first);
}

TimingStats TimingSamples::stats() const {
  if (count_ == 0) return {};
  if (bins_.empty()) return TimingStats::of(exact_);
  TimingStats stats;
  // As TimingStats::of: linear between the two samples around q (n - 1).
  const auto quantile = [&](double q) {
    const double position = q * static_cast<double>(count_ - 1);
    const auto lo = static_cast<std::uint64_t>(position);
    const std::uint64_t hi = std::min(lo + 1, count_ - 1);
    const double a = binned_at(lo), b = binned_at(hi);
    return std::min(max_, a + (position - static_cast<double>(lo)) * (b - a));  // a bin's middle may pass the max
  };
  stats.median = quantile(0.5);
  stats.p95 = quantile(0.95);
  stats.p99 = quantile(0.99);
  stats.max = max_;
  stats.mean = sum_ / static_cast<double>(count_);
  return stats;
}

}  // namespace tether
