// The per-frame times of a run, for its summary (TimingStats): every sample as it was up to
// kExact of them, then a histogram of bins 0.1 % wide, so that a daemon running for days keeps a
// record of bounded size (a few thousand bins at most for times between 1 us and a minute) and
// its percentiles are off by at most 0.05 %. The mean and the maximum stay exact.
#pragma once

#include <tether/engine/pipeline.hpp>

#include <cstddef>
#include <cstdint>
#include <map>
#include <vector>

namespace tether {

class TimingSamples {
 public:
  static constexpr std::size_t kExact = 10000;

  void add(double ms);
  std::size_t size() const { return static_cast<std::size_t>(count_); }
  TimingStats stats() const;

 private:
  static int bin_of(double ms);
  static double value_of(int bin);
  void add_to_bins(double ms) { ++bins_[bin_of(ms)]; }
  /// The histogram's value of the sample at `rank` (0-based, in sorted order).
  double binned_at(std::uint64_t rank) const;

  std::vector<double> exact_;          ///< until there are kExact
  std::map<int, std::uint64_t> bins_;  ///< after: bin -> samples
  std::uint64_t count_ = 0;
  double sum_ = 0.0, max_ = 0.0;
};

}  // namespace tether
