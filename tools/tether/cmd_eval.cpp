// tether eval REF EST: APE, RPE and corruptions of an estimated trajectory against a reference,
// with evo's conventions (see tether/engine/eval.hpp), as text, JSON and a plot.
#include "commands.hpp"

#include <tether/engine/eval.hpp>
#include <tether/io.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>

namespace tether::cli {
namespace {

struct EvalOptions {
  std::string ref_path;
  std::string est_path;
  std::string format = "auto";
  std::string ref_times;
  std::string est_times;
  std::string align = "none";
  double max_diff_s = 0.01;
  double t_offset_s = 0.0;
  double rpe_delta = 1.0;
  std::string rpe_unit = "frames";
  double corruption_threshold_m = 2.0;
  double corruption_recovery_s = 1.0;
  bool json = false;
  std::string plot;
  std::string map;
  std::string intervals;
  std::string title;
};

// A failed input (missing, malformed, no overlap) is the user's to fix: exit status 2.
int fail_input(const Status& status) {
  std::cerr << "tether eval: " << status.message() << "\n";
  return kExitInvalid;
}

// "tum" for 8 numbers on the first data line, "kitti" for 12; empty when neither.
std::string guess_format(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::size_t count = 0;
    bool in_token = false;
    for (char c : line) {
      const bool separator = c == ' ' || c == '\t' || c == ',' || c == '\r';
      if (!separator && !in_token) ++count;
      in_token = !separator;
    }
    if (count == 8) return "tum";
    if (count == 12) return "kitti";
    return "";
  }
  return "";
}

Result<std::vector<ReferencePose>> load_trajectory(const std::string& path, const std::string& format,
                                                   const std::vector<double>* stamps) {
  if (format == "tum") return read_tum(path);
  return read_kitti(path, stamps);
}

int eval_main(const EvalOptions& o) {
  EvalSettings settings;
  if (!parse_align_mode(o.align, &settings.align)) {
    std::cerr << "tether eval: --align: '" << o.align << "' is not one of none, se3, sim3\n";
    return kExitInvalid;
  }
  if (!parse_delta_unit(o.rpe_unit, &settings.rpe.unit)) {
    std::cerr << "tether eval: --rpe-unit: '" << o.rpe_unit << "' is not one of m, frames\n";
    return kExitInvalid;
  }
  settings.association.max_diff_s = o.max_diff_s;
  settings.association.est_offset_s = o.t_offset_s;
  settings.rpe.delta = o.rpe_delta;
  settings.corruption.threshold_m = o.corruption_threshold_m;
  settings.corruption.recovery_s = o.corruption_recovery_s;

  std::string format = o.format;
  if (format == "auto") {
    format = guess_format(o.ref_path);
    if (format.empty()) format = guess_format(o.est_path);
    // Neither file tells (missing, empty, malformed): the TUM reader then says what is wrong.
    if (format.empty()) format = "tum";
  }
  if (format != "tum" && format != "kitti") {
    std::cerr << "tether eval: --format: '" << format << "' is not one of tum, kitti\n";
    return kExitInvalid;
  }
  if (format == "tum" && (!o.ref_times.empty() || !o.est_times.empty())) {
    std::cerr << "tether eval: --ref-times / --est-times are for KITTI files; TUM files carry their stamps\n";
    return kExitInvalid;
  }

  std::vector<double> ref_stamps, est_stamps;
  if (!o.ref_times.empty()) {
    auto stamps = read_stamps(o.ref_times);
    if (!stamps) return fail_input(stamps.status());
    ref_stamps = std::move(stamps.value());
  }
  if (!o.est_times.empty()) {
    auto stamps = read_stamps(o.est_times);
    if (!stamps) return fail_input(stamps.status());
    est_stamps = std::move(stamps.value());
  }
  // One stamp file serves both trajectories when they are equally long (KITTI's times.txt).
  auto ref = load_trajectory(o.ref_path, format, o.ref_times.empty() ? nullptr : &ref_stamps);
  if (!ref) return fail_input(ref.status());
  const std::vector<double>* est_stamps_for_read = nullptr;
  if (!o.est_times.empty()) {
    est_stamps_for_read = &est_stamps;
  } else if (!o.ref_times.empty()) {
    est_stamps_for_read = &ref_stamps;
  }
  auto est = load_trajectory(o.est_path, format, nullptr);
  if (!est) return fail_input(est.status());
  if (format == "kitti") {
    if (est_stamps_for_read) {
      if (est_stamps_for_read->size() != est->size()) {
        std::cerr << "tether eval: " << o.est_path << ": " << est->size() << " poses but "
                  << (o.est_times.empty() ? o.ref_times : o.est_times) << " has " << est_stamps_for_read->size() << " stamps"
                  << (o.est_times.empty() ? " (give --est-times)" : "") << "\n";
        return kExitInvalid;
      }
      for (std::size_t i = 0; i < est->size(); ++i) (*est)[i].stamp = (*est_stamps_for_read)[i];
    } else if (ref->size() != est->size()) {
      // Without stamps the poses pair up by line, which is only meaningful line for line (evo's rule).
      std::cerr << "tether eval: KITTI files without stamps must have as many poses: " << o.ref_path << " has " << ref->size()
                << ", " << o.est_path << " has " << est->size() << " (give --ref-times / --est-times)\n";
      return kExitInvalid;
    }
  }
  if (ref->empty()) return fail_input(Status::error(Status::Code::kInvalidArgument, o.ref_path + ": no poses"));
  if (est->empty()) return fail_input(Status::error(Status::Code::kInvalidArgument, o.est_path + ": no poses"));

  auto report = evaluate_trajectories(ref.value(), est.value(), settings);
  if (!report) return fail_input(report.status());

  if (o.json) {
    std::cout << format_eval_json(report.value()) << "\n";
  } else {
    std::printf("%-15s %s (%zu poses)\n", "  reference", o.ref_path.c_str(), ref->size());
    std::printf("%-15s %s (%zu poses)\n", "  estimate", o.est_path.c_str(), est->size());
    std::cout << format_eval_text(report.value());
  }

  if (!o.plot.empty()) {
    PlotSettings plot;
    plot.title = o.title;
    PointCloud map;
    if (!o.map.empty()) {
      auto cloud = read_point_cloud(o.map);
      if (!cloud) return fail_input(cloud.status());
      map = std::move(cloud.value());
      plot.map = &map;
    }
    if (!o.intervals.empty()) {
      auto intervals = read_challenge_intervals(o.intervals);
      if (!intervals) return fail_input(intervals.status());
      plot.intervals = std::move(intervals.value());
    }
    if (Status s = write_eval_plot(o.plot, report.value(), plot); !s) {
      std::cerr << "tether eval: --plot: " << s.message() << "\n";
      return s.code() == Status::Code::kInvalidArgument ? kExitInvalid : kExitFailure;
    }
    if (!o.json) std::cout << "\n  plot          " << o.plot << "\n";
  } else if (!o.map.empty() || !o.intervals.empty()) {
    std::cerr << "tether eval: --map and --intervals only matter with --plot\n";
  }
  return kExitOk;
}

void add_eval_command(CLI::App& app, std::function<int()>& body) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* sub = app.add_subcommand(
      "eval", "Evaluate an estimated trajectory against a reference: APE, RPE (evo's conventions) and corruptions");
  sub->add_option("ref", o->ref_path, "reference trajectory (ground truth)")->required();
  sub->add_option("est", o->est_path, "estimated trajectory")->required();
  sub->add_option("--format", o->format, "tum, kitti, or auto (8 numbers a line: tum, 12: kitti)")->capture_default_str();
  sub->add_option("--ref-times", o->ref_times,
                  "KITTI: stamps of the reference, one a line [s] (also the estimate's if it has as many poses)");
  sub->add_option("--est-times", o->est_times, "KITTI: stamps of the estimate, one a line [s]");
  sub->add_option("--align", o->align, "none, se3 or sim3 (Umeyama); applies to APE, RPE and corruptions")->capture_default_str();
  sub->add_option("--max-diff", o->max_diff_s, "largest stamp difference of an associated pair [s]")->capture_default_str();
  sub->add_option("--t-offset", o->t_offset_s, "added to the estimate's stamps before association [s]")->capture_default_str();
  sub->add_option("--rpe-delta", o->rpe_delta, "RPE pair spacing, in --rpe-unit")->capture_default_str();
  sub->add_option("--rpe-unit", o->rpe_unit, "m (path of the estimate) or frames")->capture_default_str();
  sub->add_option("--corruption-threshold", o->corruption_threshold_m,
                  "an estimate farther than this from the reference is corrupted [m]")
      ->capture_default_str();
  sub->add_option("--corruption-recovery", o->corruption_recovery_s,
                  "a corrupted estimate is back once within the threshold this long [s]")
      ->capture_default_str();
  sub->add_flag("--json", o->json, "print the results as JSON on stdout");
  sub->add_option("--plot", o->plot, "write a figure: FILE.png, FILE.svg or FILE.pdf");
  sub->add_option("--map", o->map, "point-cloud map (PCD/PLY) drawn top-down under the trajectories in the plot");
  sub->add_option("--intervals", o->intervals, "challenge intervals CSV (start_s,end_s,label) shaded in the plot");
  sub->add_option("--title", o->title, "title of the plot");
  sub->callback([o, &body] { body = [o] { return eval_main(*o); }; });
}

}  // namespace
TETHER_REGISTER_COMMAND(add_eval_command);
}  // namespace tether::cli
