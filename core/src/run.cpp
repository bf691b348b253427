// run_pipeline: a source, a localization session and sinks, with a recorder of what happened
// (timings, the summary, the evaluation against the source's reference and its plot).
#include <tether/engine/eval.hpp>
#include <tether/engine/pipeline.hpp>
#include <tether/engine/pipeline_settings.hpp>
#include <tether/engine/session.hpp>
#include <tether/io.hpp>
#include <tether/log.hpp>
#include <tether/sink.hpp>
#include <tether/source.hpp>

#include "pipeline_parts.hpp"
#include "timing_samples.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>

namespace tether {

TimingStats TimingStats::of(std::vector<double> samples) {
  TimingStats stats;
  if (samples.empty()) return stats;
  std::sort(samples.begin(), samples.end());
  const auto quantile = [&](double q) {
    const double position = q * static_cast<double>(samples.size() - 1);
    const std::size_t lo = static_cast<std::size_t>(position);
    const std::size_t hi = std::min(lo + 1, samples.size() - 1);
    return samples[lo] + (position - static_cast<double>(lo)) * (samples[hi] - samples[lo]);
  };
  stats.median = quantile(0.5);
  stats.p95 = quantile(0.95);
  stats.p99 = quantile(0.99);
  stats.max = samples.back();
  double sum = 0.0;
  for (double s : samples) sum += s;
  stats.mean = sum / static_cast<double>(samples.size());
  return stats;
}

namespace {

nlohmann::json timing_json(const TimingStats& t) {
  return {{"median", t.median}, {"p95", t.p95}, {"p99", t.p99}, {"mean", t.mean}, {"max", t.max}};
}

}  // namespace

std::string RunSummary::to_json() const {
  nlohmann::json j;
  j["frames"] = frames;
  j["dropped_frames"] = dropped_frames;
  j["imu_samples"] = imu_samples;
  j["reference_poses"] = reference_poses;
  j["aux_measurements"] = aux_measurements;
  j["points_in"] = points_in;
  j["points_out"] = points_out;
  j["data_duration_s"] = data_duration;
  j["wall_time_s"] = wall_time;
  j["real_time_factor"] = real_time_factor;
  j["estimator"] = estimator;
  j["timings_ms"] = {
      {"preprocess", timing_json(preprocess_ms)}, {"optimize", timing_json(optimize_ms)}, {"total", timing_json(total_ms)},
      {"latency", timing_json(latency_ms)}};
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& [name, stats] : stage_ms) stages[name] = timing_json(stats);
  j["timings_ms"]["stages"] = stages;
  j["output_dir"] = output_dir;
  j["status_counts"] = status_counts;
  j["live"] = {{"resets", resets},
               {"reset_stamps", reset_stamps},
               {"stale_dropped", stale_dropped},
               {"dropped_scans", front_end_drops}};
  if (evaluated) {
    j["evaluation"] = {{"poses", evaluated_poses},
                       {"ate_rmse_m", ate_rmse},
                       {"ate_mean_m", ate_mean},
                       {"ate_std_m", ate_std},
                       {"ate_median_m", ate_median},
                       {"ate_max_m", ate_max},
                       {"rotation_rmse_deg", rotation_rmse_deg},
                       {"corruptions", corruptions},
                       {"time_corrupted_s", time_corrupted}};
  }
  j["estimator_stats"] = {{"backend_evaluations", backend_evaluations}, {"marginalized_frames", marginalized_frames}};
  if (init.attempts > 0) {
    j["global_initialization"] = {{"attempts", init.attempts},     {"verified", init.verified},     {"stamp", init.stamp},
                                  {"compute_ms", init.compute_ms}, {"gravity_ms", init.gravity_ms}, {"search_ms", init.search_ms},
                                  {"refine_ms", init.refine_ms}};
  }
  if (relocalization_attempts > 0) {
    j["relocalization"] = {
        {"attempts", relocalization_attempts}, {"verified", relocalizations}, {"wrong", wrong_relocalizations}};
    nlohmann::json events = nlohmann::json::array();
    for (const Relocalization& r : relocalization_events) {
      const Vector3 p = r.T_world_imu.translation();
      events.push_back({{"stamp", r.stamp},
                        {"position", {p.x(), p.y(), p.z()}},
                        {"error_m", std::isfinite(r.error_m) ? nlohmann::json(r.error_m) : nlohmann::json(nullptr)}});
    }
    j["relocalization"]["events"] = events;
  }
  if (integrity_evaluated) {
    j["integrity"] = nlohmann::json::parse(format_integrity_json(integrity));
    j["consistency"] = nlohmann::json::parse(format_consistency_json(consistency));
  }
  return j.dump(2);
}

namespace {

/// The prior map as the plot draws it: its points when the session read them, else its file.
struct MapForPlot {
  std::shared_ptr<const PointCloud> points;
  std::string path;
};

/// Hands the prior map to the sinks that want it, reading it when the session did not need its
/// points. A sink that refuses it is an error of the run's set-up, before any frame.
Status give_sinks_the_map(const std::vector<std::pair<std::string, std::shared_ptr<Sink>>>& sinks, MapForPlot& map) {
  const bool wanted = std::any_of(sinks.begin(), sinks.end(), [](const auto& s) { return s.second->wants_map(); });
  if (!wanted || map.path.empty()) return Status::ok();
  if (!map.points) {
    auto points = read_point_cloud(map.path);
    if (!points) return points.status();
    map.points = std::make_shared<const PointCloud>(std::move(*points));
  }
  for (const auto& [name, sink] : sinks) {
    if (!sink->wants_map()) continue;
    if (Status s = sink->set_map(map.points); !s) {
      return Status::error(s.code(), "sink '" + name + "': " + s.message());
    }
  }
  return Status::ok();
}

/// Collects what a run did, frame by frame, and turns it into the summary at the end.
class RunRecorder {
 public:
  explicit RunRecorder(std::string output_dir) { summary_.output_dir = std::move(output_dir); }

  void event(double stamp) {
    if (!any_event_) first_stamp_ = stamp;
    any_event_ = true;
    last_stamp_ = std::max(last_stamp_, stamp);
  }
  void scan_in(const PointCloud& cloud) { summary_.points_in += cloud.size(); }
  void reference(const ReferencePose& pose) {
    ++summary_.reference_poses;
    reference_.push_back(pose);
  }
  void aux() { ++summary_.aux_measurements; }

  void frame(const SessionFrame& f, bool with_estimator) {
    const FrameOutput& output = f.output;
    if (output.status == TrackingStatus::kNoScans) {  // a report, not a frame: no times, no estimate
      ++summary_.status_counts[to_string(output.status)];
      return;
    }
    for (const auto& [name, ms] : f.stage_ms) stage_times_[name].add(ms);
    if (with_estimator) {
      stage_times_["estimator: source model"].add(output.timings.model_ms);
      stage_times_["estimator: pre-alignment"].add(output.timings.prealign_ms);
      stage_times_["estimator: window solve"].add(output.timings.solve_ms);
      stage_times_["estimator: covariance"].add(output.timings.covariance_ms);
      stage_times_["estimator: marginalization"].add(output.timings.marginalize_ms);
    }
    ++summary_.status_counts[to_string(output.status)];
    preprocess_times_.add(output.timings.preprocess_ms);
    optimize_times_.add(output.timings.optimize_ms);
    total_times_.add(output.timings.total_ms);
    latency_times_.add(output.latency_ms);
    if (output.status != TrackingStatus::kInitializing && keep_estimates()) {
      estimate_.push_back(ReferencePose{output.stamp, output.T_world_imu});
      estimate_status_.push_back(output.status);
      estimate_covariance_.push_back(output.covariance);
    }
  }

  double data_elapsed() const { return any_event_ ? last_stamp_ - first_stamp_ : 0.0; }

  /// The summary, with the evaluation and the plot when the source had a reference.
  RunSummary finish(const SessionStats& session, const std::string& estimator, double wall_time, const SourceInfo& info,
                    const MapForPlot& map, const RunOptions& options) {
    RunSummary& summary = summary_;
    summary.estimator = estimator;
    summary.frames = session.frames;
    summary.dropped_frames = session.dropped_frames;
    summary.points_out = session.points_out;
    summary.imu_samples = session.imu_samples;
    summary.init = session.init;
    summary.relocalization_attempts = session.relocalization_attempts;
    summary.resets = session.resets;
    summary.reset_stamps = session.reset_stamps;
    summary.stale_dropped = session.stale_dropped;
    summary.front_end_drops = session.front_end_drops;
    summary.relocalizations = session.relocalizations.size();
    for (const SessionStats::Relocalization& r : session.relocalizations) {
      summary.relocalization_events.push_back(RunSummary::Relocalization{r.stamp, r.T_world_imu, NAN});
    }
    summary.backend_evaluations = session.estimator.backend_evaluations;
    summary.marginalized_frames = session.estimator.marginalized;
    summary.wall_time = wall_time;
    summary.data_duration = data_elapsed();
    summary.real_time_factor = summary.wall_time > 0.0 ? summary.data_duration / summary.wall_time : 0.0;
    summary.preprocess_ms = preprocess_times_.stats();
    summary.optimize_ms = optimize_times_.stats();
    summary.total_ms = total_times_.stats();
    summary.latency_ms = latency_times_.stats();
    for (auto& [name, times] : stage_times_) summary.stage_ms[name] = times.stats();
    if (!reference_.empty()) {
      // The source's reference next to the estimate, for `tether eval reference.tum trajectory.tum --plot`.
      const std::string path = (std::filesystem::path(options.output_dir) / "reference.tum").string();
      errno = 0;
      std::ofstream ref_out(path);
      for (const ReferencePose& p : reference_) ref_out << format_tum(p.stamp, p.T_world_imu) << "\n";
      ref_out.close();
      if (!ref_out) output_errors_.push_back(path + ": cannot write the reference trajectory" + errno_text());
    }
    if (!reference_.empty() && !estimate_.empty()) evaluate(info, map, options);
    const std::string summary_path = (std::filesystem::path(options.output_dir) / "summary.json").string();
    errno = 0;
    std::ofstream out(summary_path);
    out << summary.to_json() << "\n";
    out.close();
    if (!out) output_errors_.push_back(summary_path + ": cannot write the summary" + errno_text());
    return summary;
  }

  /// The files finish() could not write (a full disk, a read-only folder), one message each.
  const std::vector<std::string>& output_errors() const { return output_errors_; }

 private:
  /// The estimates are kept for the evaluation against the source's reference: from the first
  /// reference pose, or for the first kProbationFrames frames (a reference may come a little
  /// after the scans). A source that has given none by then (a robot's live drivers) has none:
  /// what was kept is let go, so that a daemon's memory stays flat.
  static constexpr std::size_t kProbationFrames = 600;
  bool keep_estimates() {
    if (summary_.reference_poses > 0) return true;
    if (++frames_without_reference_ <= kProbationFrames) return true;
    if (!estimate_.empty()) {
      std::vector<ReferencePose>().swap(estimate_);
      std::vector<TrackingStatus>().swap(estimate_status_);
      std::vector<Matrix6>().swap(estimate_covariance_);
    }
    return false;
  }

  static std::string errno_text() { return errno != 0 ? std::string(" (") + std::strerror(errno) + ")" : std::string(); }

  void evaluate(const SourceInfo& info, const MapForPlot& map, const RunOptions& options) {
    RunSummary& summary = summary_;
    EvalSettings eval;
    eval.compute_rpe = false;
    eval.association.max_diff_s = 0.02;
    auto report = evaluate_trajectories(reference_, estimate_, eval);
    if (!report) {
      spdlog::warn("evaluation against the reference: {}", report.status().message());
      return;
    }
    summary.evaluated = true;
    summary.evaluated_poses = report->ape.translation.count;
    summary.ate_rmse = report->ape.translation.rmse;
    summary.ate_mean = report->ape.translation.mean;
    summary.ate_std = report->ape.translation.std;
    summary.ate_median = report->ape.translation.median;
    summary.ate_max = report->ape.translation.max;
    summary.rotation_rmse_deg = report->ape.rotation_deg.rmse;
    summary.corruptions = report->corruption.count;
    summary.time_corrupted = report->corruption.time_corrupted_s;
    std::vector<TrackingStatus> statuses;
    for (std::size_t k : report->association.est_indices) statuses.push_back(estimate_status_[k]);
    summary.integrity = evaluate_integrity(report->stamps, report->ape.translation_m, statuses);
    summary.integrity_evaluated = true;
    std::vector<Isometry3> ref_poses, est_poses;
    std::vector<Matrix6> covariances;
    for (std::size_t i = 0; i < report->association.size(); ++i) {
      ref_poses.push_back(reference_[report->association.ref_indices[i]].T_world_imu);
      est_poses.push_back(estimate_[report->association.est_indices[i]].T_world_imu);
      covariances.push_back(estimate_covariance_[report->association.est_indices[i]]);
    }
    summary.consistency = evaluate_consistency(ref_poses, est_poses, covariances, statuses);
    for (RunSummary::Relocalization& r : summary.relocalization_events) {
      const auto near =
          std::min_element(reference_.begin(), reference_.end(), [&](const ReferencePose& a, const ReferencePose& b) {
            return std::abs(a.stamp - r.stamp) < std::abs(b.stamp - r.stamp);
          });
      if (std::abs(near->stamp - r.stamp) > eval.association.max_diff_s) continue;
      const Isometry3 E = near->T_world_imu.inverse() * r.T_world_imu;
      r.error_m = E.translation().norm();
      const double angle = Eigen::AngleAxisd(E.linear()).angle();
      if (r.error_m > 1.0 || angle > 5.0 * M_PI / 180.0) ++summary.wrong_relocalizations;
    }
    if (!options.plot) return;
    PlotSettings plot;
    plot.title = info.description.empty() ? std::string("tether run") : info.description;
    plot.est_label = "tether";
    plot.est_status = statuses;
    const std::string& map_path = map.path;
    std::optional<PointCloud> read_map;
    if (map.points) {
      plot.map = map.points.get();
    } else if (!map_path.empty()) {
      if (auto read = read_point_cloud(map_path)) {
        read_map = std::move(*read);
        plot.map = &*read_map;
      }
    }
    // Challenge intervals shipped beside the source's map (the simulator and dataset folders).
    const std::filesystem::path intervals_path = std::filesystem::path(map_path).parent_path() / "intervals.csv";
    if (!map_path.empty() && std::filesystem::exists(intervals_path)) {
      if (auto intervals = read_challenge_intervals(intervals_path.string())) plot.intervals = std::move(*intervals);
    }
    const std::string path = (std::filesystem::path(options.output_dir) / "plot.png").string();
    if (Status s = write_eval_plot(path, *report, plot); s) {
      summary.plot_path = path;
    } else {
      spdlog::warn("plot: {}", s.message());
    }
  }

  RunSummary summary_;
  std::vector<std::string> output_errors_;
  TimingSamples preprocess_times_, optimize_times_, total_times_, latency_times_;
  std::map<std::string, TimingSamples> stage_times_;
  std::size_t frames_without_reference_ = 0;
  std::vector<ReferencePose> reference_, estimate_;
  std::vector<TrackingStatus> estimate_status_;  ///< of each estimated pose
  std::vector<Matrix6> estimate_covariance_;     ///< of each estimated pose (FrameOutput::covariance)
  double first_stamp_ = 0.0, last_stamp_ = 0.0;
  bool any_event_ = false;
};

}  // namespace

Result<RunSummary> run_pipeline(const Config& pipeline, const ModuleHost& host, const RunOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(options.output_dir, ec);
  if (ec) return Status::error(Status::Code::kIoError, options.output_dir + ": cannot create the output folder: " + ec.message());
  try {
    auto settings = read_pipeline_settings(pipeline);
    if (!settings) return settings.status();
    ModuleContext context;
    context.base_dir = pipeline.base_dir();
    context.output_dir = options.output_dir;
    context.num_threads = settings->run.threads;
    context.stop = options.stop;
    const long max_frames = options.max_frames >= 0 ? options.max_frames : settings->run.max_frames;

    auto source = detail::make_module<Source>(host, pipeline["source"], "module", context);
    if (!source) return source.status();
    const SourceInfo info = (*source)->info();
    spdlog::info("source: {}", info.description.empty() ? pipeline["source"]["module"].scalar() : info.description);
    auto setup = make_session_setup(pipeline, *settings, host, context, info);
    if (!setup) return setup.status();
    std::vector<std::pair<std::string, std::shared_ptr<Sink>>> sinks;
    const Config sink_nodes = pipeline["sinks"];
    for (std::size_t i = 0; i < sink_nodes.size(); ++i) {
      auto sink = detail::make_module<Sink>(host, sink_nodes[i], "module", context);
      if (!sink) return sink.status();
      sinks.emplace_back(detail::instance_name(sink_nodes[i], "module"), std::move(*sink));
    }
    MapForPlot plot_map{setup->map_points, setup->map_path};
    if (Status s = give_sinks_the_map(sinks, plot_map); !s) return s;
    LocalizationSession session(std::move(*setup));
    const bool with_estimator = session.estimator_settings() != nullptr;
    RunRecorder recorder(options.output_dir);
    std::vector<bool> sink_ok(sinks.size(), true);
    // What went wrong with the outputs: the run goes on (the other sinks still get every frame)
    // and fails at its end, so that an incomplete output never passes for a complete one.
    std::vector<std::string> output_errors;
    const auto deliver = [&](const std::vector<SessionFrame>& frames) {
      for (const SessionFrame& f : frames) {
        recorder.frame(f, with_estimator);
        for (std::size_t k = 0; k < sinks.size(); ++k) {
          if (!sink_ok[k]) continue;
          if (Status s = sinks[k].second->write(f.output); !s) {
            spdlog::error("sink '{}': {}; it gets no more frames", sinks[k].first, s.message());
            sink_ok[k] = false;
            output_errors.push_back("sink '" + sinks[k].first + "': " + s.message());
          }
        }
      }
      if (!frames.empty() && options.on_progress) {
        options.on_progress(RunProgress{session.status().frames, recorder.data_elapsed(), info.num_scans, info.duration});
      }
    };

    const auto wall_start = std::chrono::steady_clock::now();
    Status stop_status;
    bool end_of_stream = false;
    while (options.stop == nullptr || !options.stop->load()) {
      const SessionStatus counts = session.status();
      if (max_frames >= 0 && static_cast<long>(counts.frames + counts.dropped_frames) >= max_frames) break;
      Event event;
      Status status = (*source)->next(event);
      if (status.code() == Status::Code::kEndOfStream) {
        end_of_stream = true;
        break;
      }
      if (!status) {
        stop_status = status;
        break;
      }
      recorder.event(stamp_of(event));
      if (auto* imu = std::get_if<ImuSample>(&event)) {
        deliver(session.add_imu(*imu));
      } else if (auto* ref = std::get_if<ReferencePose>(&event)) {
        recorder.reference(*ref);
        deliver(session.add_reference(*ref));
      } else if (auto* aux = std::get_if<AuxMeasurement>(&event)) {
        recorder.aux();
        session.add_aux(*aux);
      } else if (auto* scan = std::get_if<Scan>(&event)) {
        recorder.scan_in(*scan->cloud);
        deliver(session.add_scan(std::move(*scan)));
      }
    }
    if (end_of_stream) deliver(session.finish());
    if (options.on_progress) {
      options.on_progress(RunProgress{session.status().frames, recorder.data_elapsed(), info.num_scans, info.duration, true});
    }
    if (options.stop != nullptr && options.stop->load())
      spdlog::warn("stopped by a signal after {} frames", session.status().frames);
    for (auto& [name, sink] : sinks) {
      if (Status s = sink->finish(); !s) {
        spdlog::error("sink '{}': {}", name, s.message());
        output_errors.push_back("sink '" + name + "': " + s.message());
      }
    }
    const double wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    const std::string estimator = session.estimator_settings() ? to_string(session.estimator_settings()->mode) : "none";
    RunSummary summary = recorder.finish(session.stats(), estimator, wall_time, info, plot_map, options);
    if (!stop_status) return stop_status;
    output_errors.insert(output_errors.end(), recorder.output_errors().begin(), recorder.output_errors().end());
    if (!output_errors.empty()) {
      std::string message = "the run's output is incomplete: " + output_errors.front();
      for (std::size_t i = 1; i < output_errors.size(); ++i) message += "; " + output_errors[i];
      return Status::error(Status::Code::kIoError, message);
    }
    return summary;
  } catch (const ConfigError& e) {
    return Status::error(Status::Code::kInvalidArgument, e.what());
  }
}

}  // namespace tether
