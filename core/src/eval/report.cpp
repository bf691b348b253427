// The evaluation summary as text for people and as JSON for scripts.
#include <tether/engine/eval.hpp>
#include <tether/lie.hpp>

#include <nlohmann/json.hpp>

#include <cstdarg>
#include <cstdio>

namespace tether {
namespace {

std::string printf_string(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string printf_string(const char* format, ...) {
  char buffer[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buffer, sizeof(buffer), format, args);
  va_end(args);
  return buffer;
}

std::string stats_row(const char* name, const ErrorStats& s) {
  return printf_string("  %-17s %12.6f %12.6f %12.6f %12.6f %12.6f %12.6f %7zu\n", name, s.rmse, s.mean, s.median, s.std, s.min,
                       s.max, s.count);
}

constexpr const char* kStatsHeader =
    "                            rmse         mean       median          std          min          max   count\n";

nlohmann::json stats_json(const ErrorStats& s) {
  return {{"count", s.count}, {"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median},
          {"std", s.std},     {"min", s.min},   {"max", s.max},   {"sse", s.sse}};
}

double rotation_deg(const Matrix3& R) { return so3_log(R).norm() * 180.0 / 3.14159265358979323846; }

}  // namespace

std::string format_eval_text(const EvalReport& report) {
  const EvalSettings& settings = report.settings;
  std::string out;
  out += printf_string("  %-13s %zu of %zu reference and %zu estimated poses (max diff %g s", "associated",
                       report.association.size(), report.ref_poses, report.est_poses, settings.association.max_diff_s);
  if (settings.association.est_offset_s != 0.0) out += printf_string(", offset %g s", settings.association.est_offset_s);
  out += ")\n";
  if (settings.align == AlignMode::kNone) {
    out += printf_string("  %-13s none\n", "alignment");
  } else {
    const SimilarityTransform& a = report.alignment;
    out += printf_string("  %-13s %s: rotation %.4f deg, translation %.4f m", "alignment", to_string(settings.align),
                         rotation_deg(a.R_ref_est), a.t_ref_est.norm());
    if (settings.align == AlignMode::kSim3) out += printf_string(", scale %.6f", a.scale);
    out += "\n";
  }
  if (!report.stamps.empty()) {
    out += printf_string("  %-13s %.3f s (%.3f .. %.3f s)\n", "duration", report.stamps.back() - report.stamps.front(),
                         report.stamps.front(), report.stamps.back());
  }

  out += "\nAPE\n";
  out += kStatsHeader;
  out += stats_row("translation [m]", report.ape.translation);
  out += stats_row("rotation [deg]", report.ape.rotation_deg);

  out += printf_string("\nRPE (delta %g %s, consecutive pairs, chosen on the estimate's %s)\n", settings.rpe.delta,
                       to_string(settings.rpe.unit), settings.rpe.unit == DeltaUnit::kMetres ? "path" : "indices");
  if (report.rpe_status.is_ok()) {
    out += kStatsHeader;
    out += stats_row("translation [m]", report.rpe.translation);
    out += stats_row("rotation [deg]", report.rpe.rotation_deg);
  } else {
    out += "  not computed: " + report.rpe_status.message() + "\n";
  }

  const CorruptionResult& c = report.corruption;
  out += printf_string("\nCorruptions (APE translation > %g m until back within it for %g s, alignment %s)\n",
                       settings.corruption.threshold_m, settings.corruption.recovery_s, to_string(settings.align));
  const double percent = c.duration_s > 0.0 ? 100.0 * c.time_corrupted_s / c.duration_s : 0.0;
  out += printf_string("  %-13s %zu\n", "count", c.count);
  out += printf_string("  %-13s %.3f s of %.3f s (%.1f %%)\n", "corrupted", c.time_corrupted_s, c.duration_s, percent);
  for (std::size_t i = 0; i < c.episodes.size(); ++i) {
    const CorruptionEpisode& e = c.episodes[i];
    out += printf_string("  #%-4zu %12.3f .. %12.3f s  (%9.3f s, peak %.3f m%s)\n", i + 1, e.start_s, e.end_s,
                         e.end_s - e.start_s, e.peak_error_m, e.recovered ? "" : ", never recovered");
  }
  return out;
}

std::string format_eval_json(const EvalReport& report, int indent) {
  const EvalSettings& settings = report.settings;
  nlohmann::json j;
  j["association"] = {{"ref_poses", report.ref_poses},
                      {"est_poses", report.est_poses},
                      {"matched", report.association.size()},
                      {"max_diff_s", settings.association.max_diff_s},
                      {"est_offset_s", settings.association.est_offset_s}};
  const SimilarityTransform& a = report.alignment;
  nlohmann::json R = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) R.push_back({a.R_ref_est(r, 0), a.R_ref_est(r, 1), a.R_ref_est(r, 2)});
  j["alignment"] = {{"mode", to_string(settings.align)},
                    {"R_ref_est", R},
                    {"t_ref_est_m", {a.t_ref_est.x(), a.t_ref_est.y(), a.t_ref_est.z()}},
                    {"scale", a.scale}};
  if (!report.stamps.empty()) {
    j["time"] = {{"start_s", report.stamps.front()},
                 {"end_s", report.stamps.back()},
                 {"duration_s", report.stamps.back() - report.stamps.front()}};
  }
  j["ape"] = {{"translation_m", stats_json(report.ape.translation)}, {"rotation_deg", stats_json(report.ape.rotation_deg)}};
  nlohmann::json rpe = {{"delta", settings.rpe.delta},
                        {"unit", settings.rpe.unit == DeltaUnit::kMetres ? "m" : "frames"},
                        {"pairs", "consecutive"}};
  if (report.rpe_status.is_ok()) {
    rpe["translation_m"] = stats_json(report.rpe.translation);
    rpe["rotation_deg"] = stats_json(report.rpe.rotation_deg);
  } else {
    rpe["error"] = report.rpe_status.message();
  }
  j["rpe"] = rpe;
  const CorruptionResult& c = report.corruption;
  nlohmann::json episodes = nlohmann::json::array();
  for (const CorruptionEpisode& e : c.episodes) {
    episodes.push_back(
        {{"start_s", e.start_s}, {"end_s", e.end_s}, {"peak_error_m", e.peak_error_m}, {"recovered", e.recovered}});
  }
  j["corruption"] = {{"threshold_m", settings.corruption.threshold_m},
                     {"recovery_s", settings.corruption.recovery_s},
                     {"alignment", to_string(settings.align)},
                     {"count", c.count},
                     {"time_corrupted_s", c.time_corrupted_s},
                     {"duration_s", c.duration_s},
                     {"episodes", episodes}};
  return j.dump(indent);
}

}  // namespace tether
