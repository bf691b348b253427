// tether sim SCENARIO.yaml --out DIR: runs the simulator (the `sim` source module, loaded through
// the module host) and writes its events as a dataset folder that the `dataset` source reads, or,
// with --format bag|mcap, as a ROS 1 bag or a ROS 2 MCAP bag in DIR (recorder/rosbag,
// recorder/rosbag2) beside the map, scenario and intervals.
#include "commands.hpp"

#include <tether/config.hpp>
#include <tether/dataset_writer.hpp>
#include <tether/engine/host.hpp>
#include <tether/params.hpp>
#include <tether/recorder.hpp>
#include <tether/source.hpp>

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

namespace tether::cli {
namespace {

namespace fs = std::filesystem;

struct SimCommandOptions {
  std::string scenario;
  std::string out;
  long long seed = -1;
  double duration = 0.0;
  int threads = 0;
  std::vector<std::string> sets;
  std::string format = "folder";
  std::vector<std::string> record_sets;
  bool no_progress = false;
};

/// Where the events go: a dataset folder, or a recorder module's file.
class EventSink {
 public:
  virtual ~EventSink() = default;
  virtual Status write(const Event& event) = 0;
  virtual Status close() = 0;
  virtual std::size_t num_scans() const = 0;
  virtual std::size_t num_points() const = 0;
  virtual std::size_t num_imu() const = 0;
  virtual std::string where() const = 0;
};

class FolderSink : public EventSink {
 public:
  Status open(const std::string& dir, const DatasetMetadata& metadata) { return writer_.open(dir, metadata); }
  Status write(const Event& event) override { return writer_.write(event); }
  Status close() override { return writer_.close(); }
  std::size_t num_scans() const override { return writer_.num_scans(); }
  std::size_t num_points() const override { return writer_.num_points(); }
  std::size_t num_imu() const override { return writer_.num_imu(); }
  std::string where() const override { return writer_.dir(); }

 private:
  DatasetWriter writer_;
};

class RecorderSink : public EventSink {
 public:
  explicit RecorderSink(std::shared_ptr<Recorder> recorder) : recorder_(std::move(recorder)) {}
  Status write(const Event& event) override { return recorder_->write(event); }
  Status close() override { return recorder_->close(); }
  std::size_t num_scans() const override { return recorder_->counts().scans; }
  std::size_t num_points() const override { return recorder_->counts().points; }
  std::size_t num_imu() const override { return recorder_->counts().imu; }
  std::string where() const override { return recorder_->path(); }

 private:
  std::shared_ptr<Recorder> recorder_;
};

/// --format -> the recorder module and the recording's file extension.
struct RecordingFormat {
  const char* format;
  const char* module;
  const char* extension;
};
constexpr RecordingFormat kRecordingFormats[] = {{"bag", "rosbag", ".bag"}, {"mcap", "rosbag2", ".mcap"}};

// A YAML single-quoted scalar: safe for any path or override text.
std::string quote(const std::string& text) {
  std::string out = "'";
  for (char c : text) {
    out += c;
    if (c == '\'') out += '\'';
  }
  return out + "'";
}

int sim_main(const SimCommandOptions& o) {
  // The scenario applies --set itself (source/sim's `set:`); a malformed one is refused here first.
  for (const std::string& set : o.sets) {
    if (!parse_assignment(set)) {
      std::cerr << "tether sim: --set '" << set << "': expected key.path=value\n";
      return kExitInvalid;
    }
  }
  ModuleHost host;
  Result<ModuleInfo> module = host.find(ModuleKind::kSource, "sim");
  if (!module) {
    std::cerr << "tether sim: " << module.status().message() << "\n";
    return kExitFailure;
  }
  // The scenario path is resolved here so that the module sees an absolute one.
  std::error_code ec;
  const fs::path scenario = fs::exists(o.scenario, ec) ? fs::absolute(o.scenario) : fs::path(o.scenario);
  std::string sets_yaml = "[";
  for (std::size_t i = 0; i < o.sets.size(); ++i) sets_yaml += (i ? ", " : "") + quote(o.sets[i]);
  sets_yaml += "]";
  Config params = Config::parse("scenario: " + quote(scenario.string()) + "\nseed: " + std::to_string(o.seed) +
                                    "\nset: " + sets_yaml + "\nduration: " + std::to_string(o.duration) +
                                    "\ncache_dir: " + quote(fs::absolute(o.out).string()) + "\n",
                                "<tether sim>");
  std::vector<Diagnostic> problems;
  ValidationOptions validation;
  validation.check_paths = false;
  validate(params, module->params, validation, problems);
  if (!problems.empty()) {
    for (const Diagnostic& d : problems) std::cerr << d.to_string() << "\n";
    return kExitInvalid;
  }
  params = with_defaults(params, module->params);

  Result<std::shared_ptr<Source>> source = host.create<Source>("sim");
  if (!source) {
    std::cerr << "tether sim: " << source.status().message() << "\n";
    return kExitFailure;
  }
  ModuleContext context;
  context.instance_name = "sim";
  context.base_dir = fs::current_path().string();
  context.output_dir = o.out;
  context.num_threads = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const auto wall_start = std::chrono::steady_clock::now();
  Status status = (*source)->configure(params, context);
  if (!status) {
    std::cerr << "tether sim: " << status.message() << "\n";
    return status.code() == Status::Code::kInternal || status.code() == Status::Code::kIoError ? kExitFailure : kExitInvalid;
  }
  const SourceInfo info = (*source)->info();

  std::unique_ptr<EventSink> sink;
  if (o.format == "folder") {
    auto folder = std::make_unique<FolderSink>();
    DatasetMetadata metadata;
    metadata.description = info.description;
    metadata.T_imu_lidar = info.T_imu_lidar.value_or(Isometry3::Identity());
    if (!(status = folder->open(o.out, metadata))) {
      std::cerr << "tether sim: " << status.message() << "\n";
      return kExitFailure;
    }
    sink = std::move(folder);
  } else {
    const RecordingFormat* format = nullptr;
    for (const RecordingFormat& f : kRecordingFormats)
      if (o.format == f.format) format = &f;
    // The recording is named after the scenario: DIR/outdoor_01.bag.
    const std::string file = (fs::path(o.out) / (fs::path(o.scenario).stem().string() + format->extension)).string();
    std::string yaml = "path: " + quote(fs::absolute(file).string()) + "\n";
    Config record_params = Config::parse(yaml, "<tether sim --format " + o.format + ">");
    try {
      apply_overrides(record_params, o.record_sets, "<--record-set>");
    } catch (const ConfigError& e) {
      std::cerr << "tether sim: " << e.what() << "\n";
      return kExitInvalid;
    }
    Result<ModuleInfo> recorder_module = host.find(ModuleKind::kRecorder, format->module);
    if (!recorder_module) {
      std::cerr << "tether sim: " << recorder_module.status().message() << "\n";
      return kExitFailure;
    }
    std::vector<Diagnostic> record_problems;
    ValidationOptions record_validation;
    record_validation.check_paths = false;
    validate(record_params, recorder_module->params, record_validation, record_problems);
    if (!record_problems.empty()) {
      for (const Diagnostic& d : record_problems)
        std::cerr << "tether sim: recorder/" << format->module << ": " << d.to_string() << "\n";
      return kExitInvalid;
    }
    auto recorder = host.create_configured<Recorder>(format->module, record_params);
    if (!recorder) {
      std::cerr << "tether sim: " << recorder.status().message() << "\n";
      return recorder.status().code() == Status::Code::kNotFound ? kExitFailure : kExitInvalid;
    }
    RecordingMetadata metadata;
    metadata.description = info.description;
    metadata.T_imu_lidar = info.T_imu_lidar.value_or(Isometry3::Identity());
    if (!(status = (*recorder)->open(metadata))) {
      std::cerr << "tether sim: " << status.message() << "\n";
      return kExitFailure;
    }
    sink = std::make_unique<RecorderSink>(*recorder);
  }
  // The module wrote map.pcd, scenario.yaml and intervals.csv into its cache folder (= --out);
  // copy them only if it put them elsewhere.
  if (!info.map_path.empty()) {
    const fs::path from = fs::path(info.map_path).parent_path();
    if (!fs::equivalent(from, o.out, ec)) {
      for (const char* name : {"map.pcd", "scenario.yaml", "intervals.csv"}) {
        fs::copy_file(from / name, fs::path(o.out) / name, fs::copy_options::overwrite_existing, ec);
      }
    }
  }

  const double duration = info.duration.value_or(0.0);
  double first_stamp = 0.0, last_stamp = 0.0;
  bool first = true;
  auto last_report = std::chrono::steady_clock::now();
  Event event;
  while (true) {
    status = (*source)->next(event);
    if (status.code() == Status::Code::kEndOfStream) break;
    if (!status) {
      std::cerr << "\ntether sim: " << status.message() << "\n";
      return kExitFailure;
    }
    const double stamp = stamp_of(event);
    if (first) first_stamp = stamp;
    first = false;
    last_stamp = stamp;
    if (!(status = sink->write(event))) {
      std::cerr << "\ntether sim: " << status.message() << "\n";
      return kExitFailure;
    }
    const auto now = std::chrono::steady_clock::now();
    if (!o.no_progress && std::holds_alternative<Scan>(event) && now - last_report > std::chrono::milliseconds(500)) {
      last_report = now;
      const double wall = std::chrono::duration<double>(now - wall_start).count();
      const double done = stamp - first_stamp;
      std::fprintf(stderr, "\r[sim] %7.1f / %.1f s  %5.1f%%  %zu frames  %.1fx real time   ", done, duration,
                   duration > 0 ? 100.0 * done / duration : 0.0, sink->num_scans(), wall > 0 ? done / wall : 0.0);
      std::fflush(stderr);
    }
  }
  if (!(status = sink->close())) {
    std::cerr << "\ntether sim: " << status.message() << "\n";
    return kExitFailure;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const double data = last_stamp - first_stamp;
  if (!o.no_progress) std::fprintf(stderr, "\n");
  std::printf("tether sim: %s: %zu frames, %zu points, %zu IMU samples, %.1f s of data in %.1f s wall (%.1fx real time)\n",
              sink->where().c_str(), sink->num_scans(), sink->num_points(), sink->num_imu(), data, wall,
              wall > 0 ? data / wall : 0.0);
  return kExitOk;
}

void add_sim_command(CLI::App& app, std::function<int()>& body) {
  auto options = std::make_shared<SimCommandOptions>();
  CLI::App* sub = app.add_subcommand("sim", "Simulate a scenario and write it as a dataset folder, a ROS 1 bag or an MCAP file");
  sub->add_option("scenario", options->scenario, "scenario YAML file (or a name in config/scenarios)")->required();
  sub->add_option("--out", options->out, "output dataset folder")->required();
  sub->add_option("--seed", options->seed, "overrides the scenario's seed");
  sub->add_option("--set", options->sets, "override a scenario key: --set trajectory.speed=1.2 (repeatable)");
  sub->add_option("--duration", options->duration, "stop after this many seconds of data");
  sub->add_option("--threads", options->threads, "worker threads (default: all cores)");
  sub->add_option("--format", options->format,
                  "folder: a dataset folder; bag: a ROS 1 bag (recorder/rosbag); mcap: a ROS 2 bag in MCAP "
                  "(recorder/rosbag2); bags go into --out, named after the scenario, beside map.pcd")
      ->check(CLI::IsMember({"folder", "bag", "mcap"}));
  sub->add_option("--record-set", options->record_sets,
                  "a recorder parameter: --record-set compression=bz2 (repeatable; see tether modules --kind recorder)");
  sub->add_flag("--no-progress", options->no_progress, "no progress on stderr");
  sub->callback([options, &body] { body = [options] { return sim_main(*options); }; });
}

}  // namespace
TETHER_REGISTER_COMMAND(add_sim_command);
}  // namespace tether::cli
