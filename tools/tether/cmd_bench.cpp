// tether bench: runs scenarios x modes x seeds and prints the paper's Tables I (ATE) and II
// (corruptions) for the simulated suite as markdown, plus per-frame timings; writes bench.json.
//
// Each cell runs config/<scenario>.yaml with `estimator.mode` and `source.seed` overridden (and
// any --set given), into <out>/<scenario>/<mode>/seed<k>/. The ATE of a cell pools every pose of
// its seeds: mean and standard deviation of the translation error over all of them.
#include "commands.hpp"

#include <tether/log.hpp>
#include <tether/engine/pipeline.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

namespace tether::cli {
namespace {

namespace fs = std::filesystem;

struct BenchOptions {
  std::vector<std::string> scenarios = {"indoor_easy",  "indoor_hard",   "outdoor_01",        "outdoor_02",
                                        "indoor_blind", "indoor_kidnap", "indoor_real_motion"};
  std::vector<std::string> modes = {"tight", "odometry", "decoupled"};
  std::vector<int> seeds = {1};
  std::vector<std::string> sets;
  std::string out = "tether_bench";
  double duration = 0.0;
  std::string config_dir;
};

// One scenario x mode: every seed's run, pooled.
struct Cell {
  std::size_t runs = 0, failed = 0, poses = 0, corruptions = 0;
  double sum = 0.0, sum_sq = 0.0;  ///< of the translation error over all poses (from mean and std)
  double time_corrupted = 0.0, data_duration = 0.0, wall_time = 0.0;
  std::vector<double> median_ms, p99_ms;
  std::string error;
  // Integrity (eval.hpp), summed over seeds.
  std::size_t on_map_violations = 0, unflagged = 0, excursions = 0, lost_in_time = 0, recovered = 0;
  double time_beyond = 0.0;
  std::size_t reloc_attempts = 0, relocalizations = 0, wrong_relocalizations = 0;
  std::map<std::string, std::vector<std::size_t>> status_buckets;
  // Consistency (eval.hpp), pooled over seeds: poses, NEES summed, poses inside the 99 % bound.
  struct Nees {
    std::size_t poses = 0;
    double sum = 0.0, inside = 0.0;
    void add(const ConsistencyGroup& g) {
      if (g.poses == 0) return;
      poses += g.poses;
      sum += g.mean_nees * static_cast<double>(g.poses);
      inside += g.inside_99 * static_cast<double>(g.poses);
    }
    double mean() const { return poses ? sum / static_cast<double>(poses) : NAN; }
    double share() const { return poses ? inside / static_cast<double>(poses) : NAN; }
  } nees_on_map, nees_off_map;

  void add(const RunSummary& s) {
    ++runs;
    reloc_attempts += s.relocalization_attempts;
    relocalizations += s.relocalizations;
    wrong_relocalizations += s.wrong_relocalizations;
    if (s.integrity_evaluated) {
      const IntegrityReport& r = s.integrity;
      on_map_violations += r.on_map_violations;
      unflagged += r.unflagged_frames;
      time_beyond += r.time_beyond_s;
      for (const IntegrityExcursion& x : r.excursions) {
        ++excursions;
        if (!std::isnan(x.lost_s) && x.lost_s - x.start_s <= 3.0) ++lost_in_time;
        if (!std::isnan(x.end_s)) ++recovered;
      }
      nees_on_map.add(s.consistency.on_map);
      nees_off_map.add(s.consistency.off_map);
      for (const auto& [status, counts] : r.counts) {
        auto& row = status_buckets[status];
        row.resize(counts.size(), 0);
        for (std::size_t k = 0; k < counts.size(); ++k) row[k] += counts[k];
      }
    }
    data_duration += s.data_duration;
    wall_time += s.wall_time;
    median_ms.push_back(s.total_ms.median);
    p99_ms.push_back(s.total_ms.p99);
    if (!s.evaluated) return;
    const double n = static_cast<double>(s.evaluated_poses);
    poses += s.evaluated_poses;
    sum += n * s.ate_mean;
    sum_sq += n * (s.ate_std * s.ate_std + s.ate_mean * s.ate_mean);
    corruptions += s.corruptions;
    time_corrupted += s.time_corrupted;
  }
  double mean() const { return poses ? sum / static_cast<double>(poses) : NAN; }
  double std_dev() const {
    if (!poses) return NAN;
    const double m = mean();
    return std::sqrt(std::max(0.0, sum_sq / static_cast<double>(poses) - m * m));
  }
};

double median_of(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::string format_cell(const Cell& c, bool ate) {
  if (c.runs == 0) return c.failed ? "failed" : "-";
  char buffer[64];
  if (ate) {
    std::snprintf(buffer, sizeof(buffer), "%.3f ± %.3f", c.mean(), c.std_dev());
  } else {
    std::snprintf(buffer, sizeof(buffer), "%zu (%.1f s)", c.corruptions, c.time_corrupted);
  }
  std::string text = buffer;
  if (c.failed) text += " (" + std::to_string(c.failed) + " failed)";
  return text;
}

void print_table(const BenchOptions& o, const std::map<std::string, std::map<std::string, Cell>>& cells, const std::string& title,
                 const std::function<std::string(const Cell&)>& format) {
  std::printf("\n%s\n\n| scenario |", title.c_str());
  for (const std::string& m : o.modes) std::printf(" %s |", m.c_str());
  std::printf("\n|---|");
  for (std::size_t i = 0; i < o.modes.size(); ++i) std::printf("---|");
  std::printf("\n");
  for (const std::string& s : o.scenarios) {
    std::printf("| %s |", s.c_str());
    for (const std::string& m : o.modes) std::printf(" %s |", format(cells.at(s).at(m)).c_str());
    std::printf("\n");
  }
}

int bench_main(const BenchOptions& o) {
  const std::string config_dir = o.config_dir.empty() ? fs::path(default_pipeline_path()).parent_path().string() : o.config_dir;
  ModuleHost host;
  std::map<std::string, std::map<std::string, Cell>> cells;
  nlohmann::json runs = nlohmann::json::array();
  const std::size_t total = o.scenarios.size() * o.modes.size() * o.seeds.size();
  std::size_t done = 0;
  for (const std::string& scenario : o.scenarios) {
    const std::string path = (fs::path(config_dir) / (scenario + ".yaml")).string();
    for (const std::string& mode : o.modes) {
      Cell& cell = cells[scenario][mode];
      for (int seed : o.seeds) {
        ++done;
        std::vector<std::string> sets = {"estimator.mode=" + mode, "source.seed=" + std::to_string(seed)};
        if (o.duration > 0.0) sets.push_back("source.duration=" + std::to_string(o.duration));
        sets.insert(sets.end(), o.sets.begin(), o.sets.end());
        std::vector<Diagnostic> problems;
        auto pipeline = load_pipeline(path, sets, problems);
        if (pipeline) {
          std::vector<Diagnostic> more = check_pipeline(*pipeline, host);
          problems.insert(problems.end(), more.begin(), more.end());
        }
        if (!problems.empty()) {
          for (const Diagnostic& d : problems) std::cerr << d.to_string() << "\n";
          std::cerr << "tether bench: " << path << " does not check; nothing was run\n";
          return kExitInvalid;
        }
        RunOptions run;
        run.output_dir = (fs::path(o.out) / scenario / mode / ("seed" + std::to_string(seed))).string();
        spdlog::info("[{}/{}] {} {} seed {}", done, total, scenario, mode, seed);
        auto summary = run_pipeline(*pipeline, host, run);
        nlohmann::json entry = {{"scenario", scenario}, {"mode", mode}, {"seed", seed}, {"output_dir", run.output_dir}};
        if (!summary) {
          ++cell.failed;
          spdlog::error("{} {} seed {}: {}", scenario, mode, seed, summary.status().message());
          entry["error"] = summary.status().message();
        } else {
          cell.add(*summary);
          entry["ate_mean"] = summary->ate_mean;
          entry["ate_std"] = summary->ate_std;
          entry["ate_rmse"] = summary->ate_rmse;
          entry["ate_max"] = summary->ate_max;
          entry["corruptions"] = summary->corruptions;
          entry["time_corrupted_s"] = summary->time_corrupted;
          entry["frames"] = summary->frames;
          entry["frame_ms_median"] = summary->total_ms.median;
          entry["frame_ms_p99"] = summary->total_ms.p99;
          entry["real_time_factor"] = summary->real_time_factor;
          if (summary->integrity_evaluated) entry["integrity"] = nlohmann::json::parse(format_integrity_json(summary->integrity));
          entry["relocalization"] = {{"attempts", summary->relocalization_attempts},
                                     {"verified", summary->relocalizations},
                                     {"wrong", summary->wrong_relocalizations}};
          spdlog::info("  ATE {:.3f} ± {:.3f} m, {} corruptions, {:.1f} ms median per frame", summary->ate_mean, summary->ate_std,
                       summary->corruptions, summary->total_ms.median);
        }
        runs.push_back(entry);
      }
    }
  }

  std::string seeds;
  for (int s : o.seeds) seeds += (seeds.empty() ? "" : ",") + std::to_string(s);
  print_table(o, cells, "Table I: ATE [m], mean ± std over every pose (seeds " + seeds + ")",
              [](const Cell& c) { return format_cell(c, true); });
  print_table(o, cells, "Table II: corruptions (estimate > 2 m from the reference), count (time)",
              [](const Cell& c) { return format_cell(c, false); });
  print_table(o, cells, "Per-frame time [ms]: median / p99 (median over seeds)", [](const Cell& c) {
    if (c.runs == 0) return std::string("-");
    char b[48];
    std::snprintf(b, sizeof(b), "%.1f / %.1f", median_of(c.median_ms), median_of(c.p99_ms));
    return std::string(b);
  });
  print_table(o, cells,
              "Integrity: frames on_map > 1 m off / frames > 2 m off for over 3 s not `lost` / excursions > 2 m "
              "(lost within 3 s, recovered) / time > 2 m [s]",
              [](const Cell& c) {
                if (c.runs == 0) return std::string("-");
                char b[96];
                std::snprintf(b, sizeof(b), "%zu / %zu / %zu (%zu, %zu) / %.1f", c.on_map_violations, c.unflagged, c.excursions,
                              c.lost_in_time, c.recovered, c.time_beyond);
                return std::string(b);
              });
  print_table(o, cells, "Re-localizations: verified / attempts, wrong", [](const Cell& c) {
    if (c.runs == 0) return std::string("-");
    char b[64];
    std::snprintf(b, sizeof(b), "%zu / %zu, %zu wrong", c.relocalizations, c.reloc_attempts, c.wrong_relocalizations);
    return std::string(b);
  });
  print_table(o, cells, "Consistency: mean NEES (goal 6) and share inside its 99 % bound, on map; off map",
              [](const Cell& c) {
                if (c.runs == 0) return std::string("-");
                const auto one = [](const Cell::Nees& n) {
                  if (n.poses == 0) return std::string("-");
                  char b[48];
                  std::snprintf(b, sizeof(b), "%.1f, %.0f %%", n.mean(), 100.0 * n.share());
                  return std::string(b);
                };
                return one(c.nees_on_map) + "; " + one(c.nees_off_map);
              });
  // Status x error bucket, per scenario and mode, pooled over seeds.
  std::printf(
      "\nStatus x error (frames, pooled over seeds)\n\n| scenario | mode | status | < 0.3 m | 0.3-1 m | 1-2 m | > 2 m "
      "|\n|---|---|---|---|---|---|---|\n");
  for (const std::string& sc : o.scenarios) {
    for (const std::string& m : o.modes) {
      for (const auto& [status, row] : cells.at(sc).at(m).status_buckets) {
        std::printf("| %s | %s | %s |", sc.c_str(), m.c_str(), status.c_str());
        for (std::size_t v : row) std::printf(" %zu |", v);
        std::printf("\n");
      }
    }
  }
  std::printf("\n");

  nlohmann::json table = nlohmann::json::object();
  for (const auto& [scenario, by_mode] : cells) {
    for (const auto& [mode, c] : by_mode) {
      table[scenario][mode] = {
          {"runs", c.runs},
          {"failed", c.failed},
          {"poses", c.poses},
          {"ate_mean", c.mean()},
          {"ate_std", c.std_dev()},
          {"corruptions", c.corruptions},
          {"time_corrupted_s", c.time_corrupted},
          {"frame_ms_median", median_of(c.median_ms)},
          {"frame_ms_p99", median_of(c.p99_ms)},
          {"integrity",
           {{"on_map_violations", c.on_map_violations},
            {"unflagged_frames", c.unflagged},
            {"excursions", c.excursions},
            {"lost_within_3s", c.lost_in_time},
            {"recovered", c.recovered},
            {"time_beyond_s", c.time_beyond},
            {"status_buckets", c.status_buckets}}},
          {"relocalization",
           {{"attempts", c.reloc_attempts}, {"verified", c.relocalizations}, {"wrong", c.wrong_relocalizations}}},
          {"consistency",
           {{"on_map", {{"poses", c.nees_on_map.poses}, {"mean_nees", c.nees_on_map.mean()}, {"inside_99", c.nees_on_map.share()}}},
            {"off_map",
             {{"poses", c.nees_off_map.poses}, {"mean_nees", c.nees_off_map.mean()}, {"inside_99", c.nees_off_map.share()}}}}}};
    }
  }
  std::error_code ec;
  fs::create_directories(o.out, ec);
  const std::string json_path = (fs::path(o.out) / "bench.json").string();
  std::ofstream out(json_path);
  out << nlohmann::json{{"seeds", o.seeds}, {"duration_s", o.duration}, {"table", table}, {"runs", runs}}.dump(2) << "\n";
  if (!out) {
    spdlog::error("{}: cannot write", json_path);
    return kExitFailure;
  }
  std::printf("bench.json: %s\n", json_path.c_str());
  for (const auto& [scenario, by_mode] : cells) {
    for (const auto& [mode, c] : by_mode) {
      if (c.failed) return kExitFailure;
    }
  }
  return kExitOk;
}

void add_bench_command(CLI::App& app, std::function<int()>& body) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* sub = app.add_subcommand("bench", "Run the simulated suite (scenarios x modes x seeds); print Tables I and II");
  sub->add_option("--scenarios", o->scenarios, "scenarios, each run from <config>/<name>.yaml")
      ->delimiter(',')
      ->capture_default_str();
  sub->add_option("--modes", o->modes, "estimator modes")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::IsMember({"tight", "odometry", "decoupled"}));
  sub->add_option("--seeds", o->seeds, "simulator seeds")->delimiter(',')->capture_default_str();
  sub->add_option("--duration", o->duration, "cut every scenario to this many seconds (0: whole)")->check(CLI::NonNegativeNumber);
  sub->add_option("--set", o->sets, "override a key of every pipeline: --set a.b.c=value (repeatable)");
  sub->add_option("--config", o->config_dir, "folder of the scenario pipelines (default: tether's config/)");
  sub->add_option("--out", o->out, "output folder (one run folder per cell, bench.json)")->capture_default_str();
  sub->callback([o, &body] { body = [o] { return bench_main(*o); }; });
}

}  // namespace
TETHER_REGISTER_COMMAND(add_bench_command);
}  // namespace tether::cli
