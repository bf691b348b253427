// tether run [PIPELINE.yaml]: runs a pipeline (config/demo.yaml by default).
#include "commands.hpp"
#include "run_ui.hpp"

#include <tether/log.hpp>
#include <tether/engine/pipeline.hpp>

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

// How the run went, in words a newcomer reads: tracked or not, lost and found again, whether the
// statuses told the truth, how fast.
void print_verdict(const RunSummary& s) {
  if (!s.evaluated) return;
  std::printf("\n  How it went: ");
  const std::size_t lost = s.status_counts.count("lost") ? s.status_counts.at("lost") : 0;
  if (s.corruptions == 0 && lost == 0) {
    std::printf("tether tracked the whole run (ATE %.3f m, never more than 2 m off).\n", s.ate_rmse);
  } else if (s.corruptions == 0) {
    std::printf(
        "tether tracked the whole run (ATE %.3f m, never more than 2 m off), though for %zu frames it was not\n"
        "  sure enough of its pose and said `lost`.\n",
        s.ate_rmse, lost);
  } else {
    std::printf("tether was more than 2 m off %zu time%s (%.1f s in all)", s.corruptions, s.corruptions == 1 ? "" : "s",
                s.time_corrupted);
    if (s.relocalizations > 0) {
      std::printf(", knew it, and found itself again %zu time%s (ATE %.3f m over the whole run).\n", s.relocalizations,
                  s.relocalizations == 1 ? "" : "s", s.ate_rmse);
    } else {
      std::printf(" and did not find itself again (ATE %.3f m).\n", s.ate_rmse);
    }
  }
  if (s.integrity_evaluated) {
    const IntegrityReport& r = s.integrity;
    if (r.on_map_violations == 0 && r.unflagged_frames == 0) {
      std::printf(
          "  Its statuses told the truth: no frame said tracking_on_map while more than 1 m off, and every\n"
          "  stretch more than 2 m off was reported `lost` within 3 s.\n");
    } else {
      std::printf(
          "  Its statuses did NOT always tell the truth: %zu frames said tracking_on_map more than 1 m off, %zu frames\n"
          "  were more than 2 m off for over 3 s without saying `lost`.\n",
          r.on_map_violations, r.unflagged_frames);
    }
  }
  if (s.wrong_relocalizations > 0) std::printf("  %zu re-localizations went to a wrong place.\n", s.wrong_relocalizations);
  if (s.real_time_factor > 0.0) {
    std::printf("  It ran %.1fx %s than real time (%.1f ms a frame, median).\n",
                s.real_time_factor >= 1.0 ? s.real_time_factor : 1.0 / s.real_time_factor,
                s.real_time_factor >= 1.0 ? "faster" : "slower", s.total_ms.median);
  }
}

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
  if (s.resets > 0 || s.stale_dropped > 0)
    std::printf("  resets            %zu (stamps jumped back; %zu stale messages dropped)\n", s.resets, s.stale_dropped);
  if (s.evaluated) {
    std::printf("  ATE [m]           rmse %.3f  mean %.3f +/- %.3f  median %.3f  max %.3f  (%zu poses, rotation rmse %.2f deg)\n",
                s.ate_rmse, s.ate_mean, s.ate_std, s.ate_median, s.ate_max, s.evaluated_poses, s.rotation_rmse_deg);
    std::printf("  corruptions       %zu (%.1f s corrupted; threshold 2 m)\n", s.corruptions, s.time_corrupted);
  }
  std::printf("  summary           %s/summary.json\n", s.output_dir.c_str());
  if (!s.plot_path.empty()) std::printf("  plot              %s\n", s.plot_path.c_str());
  print_verdict(s);
  std::printf("\n");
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
  run.max_frames = options.max_frames;
  ProgressBar progress(!options.no_progress);
  run.on_progress = [&progress](const RunProgress& p) { progress.update(p); };
  StopSignalScope signals;
  run.stop = &g_stop_requested;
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
  sub->add_option("--max-frames", options->max_frames, "stop after this many scans")
      ->check(CLI::Validator(
          [](std::string& value) {
            return !value.empty() && value[0] == '-' ? "a count of scans, 0 or more; got " + value : std::string();
          },
          "COUNT"));
  sub->add_flag("--no-progress", options->no_progress, "no progress bar");
  sub->callback([options, &body] { body = [options] { return run_main(*options); }; });
}

}  // namespace
TETHER_REGISTER_COMMAND(add_run_command);
}  // namespace tether::cli
