// Helpers for the deskew tests and tools: the module through the host, an exact MotionPrediction
// from an analytic trajectory, and a log capture.
#pragma once

#include <tether/engine/host.hpp>
#include <tether/lie.hpp>
#include <tether/params.hpp>
#include <tether/preprocessor.hpp>

#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <functional>
#include <memory>
#include <sstream>
#include <string>

namespace tether::test {

/// preprocess/deskew created and configured the way the pipeline does; null on failure (the
/// status goes to `status`).
inline std::shared_ptr<Preprocessor> make_deskew(const std::string& yaml, int num_threads = 1, Status* status = nullptr) {
  ModuleContext context;
  context.num_threads = num_threads;
  auto object =
      ModuleHost().create_configured<Preprocessor>("deskew", Config::parse(yaml.empty() ? "{}" : yaml, "test.yaml"), context);
  if (status) *status = object ? Status::ok() : object.status();
  return object ? *object : nullptr;
}

/// T_world_imu(t) for absolute t [s].
using TrajectoryFn = std::function<Isometry3(double)>;

/// The exact motion of a known trajectory, valid on [begin, end].
class ExactMotion final : public MotionPrediction {
 public:
  ExactMotion(TrajectoryFn trajectory, double begin, double end, bool has_state = true)
      : trajectory_(std::move(trajectory)), begin_(begin), end_(end), has_state_(has_state) {}
  bool relative_pose(double reference, double t, Isometry3& T_ref_t) const override {
    if (reference < begin_ || reference > end_ || t < begin_ || t > end_) return false;
    T_ref_t = trajectory_(reference).inverse() * trajectory_(t);
    if (!has_state_) T_ref_t.translation().setZero();
    return true;
  }
  bool has_state() const override { return has_state_; }

 private:
  TrajectoryFn trajectory_;
  double begin_, end_;
  bool has_state_;
};

/// Captures what tether and its modules log through spdlog's default logger while it lives.
class LogCapture {
 public:
  LogCapture() : previous_(spdlog::default_logger()) {
    auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(stream_);
    sink->set_pattern("%l %v");
    auto logger = std::make_shared<spdlog::logger>("capture", sink);
    logger->set_level(spdlog::level::debug);
    spdlog::set_default_logger(logger);
  }
  ~LogCapture() { spdlog::set_default_logger(previous_); }
  std::string text() const { return stream_.str(); }
  /// Lines at level warning.
  int warnings() const {
    std::istringstream in(stream_.str());
    int n = 0;
    for (std::string line; std::getline(in, line);) n += line.rfind("warning ", 0) == 0 ? 1 : 0;
    return n;
  }

 private:
  std::ostringstream stream_;
  std::shared_ptr<spdlog::logger> previous_;
};

}  // namespace tether::test
