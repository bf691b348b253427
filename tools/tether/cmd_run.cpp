// tether run [PIPELINE.yaml]: runs a pipeline (config/demo.yaml by default).
#include "commands.hpp"

#include <tether/log.hpp>
#include <tether/pipeline.hpp>

#include <cstdio>
#include <iostream>
#include <memory>

namespace tether::cli {
namespace {

struct RunCommandOptions {
  std::string pipeline;
  std::vector<std::string> sets;
  std::string out = "tether_out";
  long max_frames = -1;
  bool no_progress = false;
};

void print_summary(const RunSummary& s) {
  std::printf("\n  frames            %zu (%zu dropped)\n", s.frames, s.dropped_frames);
  std::printf("  imu samples       %zu\n", s.imu_samples);
  std::printf("  points            %zu in, %zu after preprocessing (%.1f%%)\n", s.points_in, s.points_out,
              s.points_in ? 100.0 * static_cast<double>(s.points_out) / static_cast<double>(s.points_in) : 0.0);
  std::printf("  data / wall time  %.2f s / %.2f s (real-time factor %.1f)\n", s.data_duration, s.wall_time, s.real_time_factor);
  std::printf("  per frame [ms]    median %.2f  p95 %.2f  p99 %.2f  (preprocessing %.2f, optimization %.2f median)\n",
              s.total_ms.median, s.total_ms.p95, s.total_ms.p99, s.preprocess_ms.median, s.optimize_ms.median);
  for (const auto& [name, t] : s.stage_ms) std::printf("    %-28s median %.3f  p99 %.3f\n", name.c_str(), t.median, t.p99);
  std::printf("  estimator         %s", s.estimator.c_str());
  for (const auto& [status, count] : s.status_counts) std::printf("  %s %zu", status.c_str(), count);
  std::printf("\n");
  if (s.evaluated) {
    std::printf("  ATE [m]           rmse %.3f  mean %.3f +/- %.3f  median %.3f  max %.3f  (%zu poses, rotation rmse %.2f deg)\n",
                s.ate_rmse, s.ate_mean, s.ate_std, s.ate_median, s.ate_max, s.evaluated_poses, s.rotation_rmse_deg);
    std::printf("  corruptions       %zu (%.1f s corrupted; threshold 2 m)\n", s.corruptions, s.time_corrupted);
  }
  std::printf("  summary           %s/summary.json\n\n", s.output_dir.c_str());
}

int run_main(const RunCommandOptions& options) {
  const std::string path = options.pipeline.empty() ? default_pipeline_path() : options.pipeline;
  std::vector<Diagnostic> problems;
  auto pipeline = load_pipeline(path, options.sets, problems);
  ModuleHost host;
  if (pipeline) {
    std::vector<Diagnostic> more = check_pipeline(*pipeline, host);
    problems.insert(problems.end(), more.begin(), more.end());
  }
  if (!problems.empty()) {
    for (const Diagnostic& d : problems) std::cerr << d.to_string() << "\n";
    std::cerr << path << ": " << problems.size() << (problems.size() == 1 ? " problem" : " problems")
              << "; nothing was run (see `tether check`)\n";
    return kExitInvalid;
  }
  spdlog::info("pipeline: {}", path);
  RunOptions run;
  run.output_dir = options.out;
  run.progress = !options.no_progress;
  run.max_frames = options.max_frames;
  auto summary = run_pipeline(*pipeline, host, run);
  if (!summary) {
    spdlog::error("{}", summary.status().message());
    return kExitFailure;
  }
  print_summary(*summary);
  return kExitOk;
}

void add_run_command(CLI::App& app, std::function<int()>& body) {
  auto options = std::make_shared<RunCommandOptions>();
  CLI::App* sub = app.add_subcommand("run", "Run a pipeline (default: the demo, config/demo.yaml)");
  sub->add_option("pipeline", options->pipeline, "pipeline YAML file");
  sub->add_option("--set", options->sets, "override a key: --set a.b.c=value (repeatable)");
  sub->add_option("--out", options->out, "output folder (summary.json, relative sink paths)")->capture_default_str();
  sub->add_option("--max-frames", options->max_frames, "stop after this many scans");
  sub->add_flag("--no-progress", options->no_progress, "no progress bar");
  sub->callback([options, &body] { body = [options] { return run_main(*options); }; });
}

}  // namespace
TETHER_REGISTER_COMMAND(add_run_command);
}  // namespace tether::cli
