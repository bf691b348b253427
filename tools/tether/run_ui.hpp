// What a person sees of a run on a terminal: a progress bar, and Ctrl-C ending the run cleanly.
#pragma once

#include <tether/engine/pipeline.hpp>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <optional>
#include <string>

namespace tether::cli {

inline std::atomic<bool> g_stop_requested{false};

extern "C" inline void handle_stop_signal(int) { g_stop_requested.store(true); }

// SIGINT and SIGTERM set g_stop_requested while it lives; the previous handlers come back after.
class StopSignalScope {
 public:
  StopSignalScope() {
    g_stop_requested.store(false);
    previous_int_ = std::signal(SIGINT, handle_stop_signal);
    previous_term_ = std::signal(SIGTERM, handle_stop_signal);
  }
  ~StopSignalScope() {
    std::signal(SIGINT, previous_int_);
    std::signal(SIGTERM, previous_term_);
  }
  StopSignalScope(const StopSignalScope&) = delete;
  StopSignalScope& operator=(const StopSignalScope&) = delete;

 private:
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

// On stderr, when it is a terminal: frames and data time, with a bar when the total is known.
class ProgressBar {
 public:
  explicit ProgressBar(bool enabled) : enabled_(enabled && isatty(STDERR_FILENO)) {}

  void update(const RunProgress& p) {
    if (p.done) return finish();
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    double fraction = -1.0;
    if (p.total_frames && *p.total_frames > 0)
      fraction = static_cast<double>(p.frames) / static_cast<double>(*p.total_frames);
    else if (p.duration && *p.duration > 0)
      fraction = p.data_time / *p.duration;
    if (fraction >= 0.0) {
      fraction = std::clamp(fraction, 0.0, 1.0);
      const int width = 30, filled = static_cast<int>(fraction * width);
      std::fprintf(stderr, "\r[%s%s] %3d%%  %zu frames  %.1f s", std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(), static_cast<int>(fraction * 100.0), p.frames, p.data_time);
    } else {
      std::fprintf(stderr, "\r%zu frames  %.1f s", p.frames, p.data_time);
    }
    std::fflush(stderr);
    drawn_ = true;
  }

  void finish() {
    if (enabled_ && drawn_) std::fprintf(stderr, "\n");
    drawn_ = false;
  }

 private:
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace tether::cli
