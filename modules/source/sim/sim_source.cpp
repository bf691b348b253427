// The `sim` source: a scenario simulated on the fly, frame by frame, as a stream of events.
#include "rng.hpp"
#include "scenario.hpp"
#include "simulator.hpp"

#include <tether/dataset_writer.hpp>
#include <tether/io.hpp>
#include <tether/module.hpp>
#include <tether/settings_table.hpp>
#include <tether/source.hpp>

#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>

namespace tether::sim {

namespace fs = std::filesystem;

namespace {

// Where `scenario: NAME` is looked up when NAME is not a file.
std::vector<fs::path> scenario_dirs() { return {fs::path(TETHER_SIM_SCENARIO_DIR), fs::path(TETHER_SIM_INSTALL_SCENARIO_DIR)}; }

// A YAML single-quoted scalar.
std::string yaml_quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

}  // namespace

/// Parameters of the sim source; `scenario` (any YAML) is read from the section itself.
struct SimSettings {
  long long seed = -1;              ///< overrides the scenario's seed (-1: keep it)
  std::vector<std::string> set;     ///< 'key.path=value' overrides of scenario keys
  double duration = 0.0;            ///< [s] 0: the scenario's
  double position_fix_rate = 0.0;   ///< [Hz] 0: no position fixes
  double position_fix_noise = 0.5;  ///< [m] per axis
  std::string cache_dir;            ///< relative to the pipeline's folder (ModuleContext::base_dir); "": see the doc
};

class SimSource : public Source {
 public:
  static const SettingsTable<SimSettings>& settings_table() {
    using S = SimSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add_any("scenario",
                "scenario file (path, or a name in config/scenarios such as outdoor_01), or the scenario itself as a map")
          .required();
      t.add("seed", "", "overrides the scenario's seed (-1: keep it)", &S::seed).at_least(-1);
      t.add("set", "", "overrides of scenario keys, 'key.path=value' each", &S::set);
      t.add("duration", "s", "length of the data (0: the scenario's); shorter cuts the route, longer stands still at its end",
            &S::duration)
          .at_least(0.0);
      t.add("position_fix_rate", "Hz",
            "emit noisy ground-truth positions of the IMU as aux measurements of kind 'position' "
            "(value [x y z sigma], like a GNSS fix; 0: none), at scan stamps",
            &S::position_fix_rate)
          .range(0.0, 100.0);
      t.add("position_fix_noise", "m", "standard deviation of each axis of those positions", &S::position_fix_noise)
          .range(0.0, 100.0);
      t.add("cache_dir", "",
            "folder for map.pcd, scenario.yaml and intervals.csv (default: <output>/<instance>, else a temp folder)",
            &S::cache_dir);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    try {
      return configure_impl(params, context);
    } catch (const ConfigError& e) {
      return Status::error(Status::Code::kInvalidArgument, e.what());
    } catch (const std::exception& e) {
      return Status::error(Status::Code::kInternal, std::string("sim: ") + e.what());
    }
  }

  Status next(Event& event) override {
    if (!sim_) return Status::error(Status::Code::kInvalidArgument, "sim: next() before a successful configure()");
    // Merge three streams by (stamp, rank): IMU before scan before reference pose at equal stamps.
    constexpr std::int64_t kNone = std::numeric_limits<std::int64_t>::max();
    // Frames of a dark rig (a kidnapping) are neither scanned nor referenced.
    while (scan_index_ < sim_->num_scans() && !sim_->scan_emitted(scan_index_)) ++scan_index_;
    while (ref_index_ < scan_index_ && !sim_->scan_emitted(ref_index_)) ++ref_index_;
    const std::int64_t t_imu = imu_index_ < sim_->num_imu() ? sim_->imu_offset_ns(imu_index_) : kNone;
    const std::int64_t t_scan = scan_index_ < sim_->num_scans() ? sim_->scan_offset_ns(scan_index_) : kNone;
    const std::int64_t t_ref = ref_index_ < scan_index_ ? sim_->scan_offset_ns(ref_index_) : kNone;
    if (pending_fix_) {
      event = *pending_fix_;
      pending_fix_.reset();
      return Status::ok();
    }
    if (t_imu == kNone && t_scan == kNone && t_ref == kNone)
      return Status::error(Status::Code::kEndOfStream, "end of simulation");
    if (t_imu <= t_scan && t_imu <= t_ref) {
      event = sim_->imu_sample(imu_index_, *imu_);
      ++imu_index_;
    } else if (t_scan <= t_ref) {
      auto cloud = std::make_shared<PointCloud>();
      sim_->make_scan(scan_index_, *cloud);
      event = Scan{scan_index_, cloud};
      ++scan_index_;
    } else {
      const ReferencePose reference = sim_->reference(ref_index_);
      event = reference;
      if (fix_every_ > 0 && ref_index_ % fix_every_ == 0) pending_fix_ = position_fix(reference);
      ++ref_index_;
    }
    return Status::ok();
  }

  SourceInfo info() const override { return info_; }

 private:
  // A GNSS-like fix from the ground truth: position plus independent Gaussian noise per axis,
  // drawn from the reference's index so that the stream does not depend on anything else.
  AuxMeasurement position_fix(const ReferencePose& reference) const {
    Rng rng(hash_key(sim_->scenario().seed, static_cast<std::uint64_t>(Stream::kAux), ref_index_));
    AuxMeasurement fix;
    fix.stamp = reference.stamp;
    fix.kind = "position";
    fix.value.resize(4);
    for (int k = 0; k < 3; ++k) fix.value(k) = reference.T_world_imu.translation()(k) + fix_noise_ * rng.normal();
    fix.value(3) = fix_noise_;
    return fix;
  }

  Status configure_impl(const Config& params, const ModuleContext& context) {
    SimSettings s;
    if (Status read = settings_table().read(params, s); !read) return read;
    Config scenario_node;
    const Config spec = params["scenario"];
    if (spec.is_map()) {
      scenario_node = spec.clone();
    } else if (spec.is_scalar()) {
      const std::string name = spec.as<std::string>();
      std::vector<fs::path> tried;
      fs::path found;
      const fs::path given = spec.resolve_path(name);
      tried.push_back(given);
      if (!context.base_dir.empty() && fs::path(name).is_relative()) tried.push_back(fs::path(context.base_dir) / name);
      for (const fs::path& dir : scenario_dirs()) tried.push_back(dir / (name + ".yaml"));
      for (const fs::path& p : tried) {
        std::error_code ec;
        if (fs::is_regular_file(p, ec)) {
          found = p;
          break;
        }
      }
      if (found.empty()) {
        std::string where;
        for (const fs::path& p : tried) where += (where.empty() ? "" : ", ") + p.string();
        return Status::error(Status::Code::kNotFound,
                             spec.location().to_string() + ": no scenario '" + name + "' (tried " + where + ")");
      }
      scenario_node = Config::load_file(found.string());
    } else {
      return Status::error(Status::Code::kInvalidArgument,
                           spec.location().to_string() + ": expected a scenario file, a scenario name or a map");
    }
    apply_overrides(scenario_node, s.set, params["set"].location().to_string());
    if (s.seed >= 0) scenario_node.set("seed", std::to_string(s.seed), "<seed>");

    Scenario scenario = parse_scenario(scenario_node);
    if (s.duration > 0.0) scenario.duration = s.duration;
    if (!scenario_node.has("seed")) scenario_node.set("seed", std::to_string(scenario.seed), "<seed>");
    // The recorded files as found, so that the scenario written next to the data still finds them.
    const std::string& trajectory_file = scenario.trajectory.recorded.file;
    if (!trajectory_file.empty()) scenario_node.set("trajectory.file", yaml_quoted(trajectory_file), "<resolved>");
    if (!scenario.imu.file.empty()) scenario_node.set("imu.file", yaml_quoted(scenario.imu.file), "<resolved>");

    Result<std::unique_ptr<Simulator>> sim = Simulator::create(scenario, std::max(1, context.num_threads));
    if (!sim) return sim.status();
    sim_ = std::move(sim.value());
    imu_ = std::make_unique<ImuGenerator>(sim_->scenario(), sim_->trajectory());

    // The prior map and the scenario's annotations go to a folder that the pipeline can read.
    fs::path cache = s.cache_dir;
    if (!cache.empty() && cache.is_relative() && !context.base_dir.empty()) cache = fs::path(context.base_dir) / cache;
    if (cache.empty()) {
      if (!context.output_dir.empty()) {
        cache = fs::path(context.output_dir) / (context.instance_name.empty() ? "sim" : context.instance_name);
      } else {
        cache = fs::temp_directory_path() / "tether_sim" / (scenario.name + "_seed" + std::to_string(scenario.seed));
      }
    }
    std::error_code ec;
    fs::create_directories(cache, ec);
    if (ec) return Status::error(Status::Code::kIoError, cache.string() + ": cannot create the folder (" + ec.message() + ")");
    const PointCloud map = sim_->make_map();
    const std::string map_path = (cache / "map.pcd").string();
    Status status = write_pcd(map_path, map);
    if (!status) return status;
    {
      std::ofstream out(cache / "scenario.yaml", std::ios::trunc);
      out << "# written by the tether simulator: the scenario as run, with its seed and overrides\n"
          << scenario_node.dump() << "\n";
      if (!out) return Status::error(Status::Code::kIoError, (cache / "scenario.yaml").string() + ": write failed");
    }
    status = write_intervals_csv((cache / "intervals.csv").string(), sim_->intervals());
    if (!status) return status;

    std::ostringstream description;
    description << "sim " << scenario.name << " (seed " << scenario.seed << "): " << sim_->world().describe() << ", "
                << scenario.sensor.model << ", " << sim_->duration() << " s";
    info_.description = description.str();
    info_.map_path = map_path;
    info_.T_imu_lidar = sim_->scenario().T_imu_lidar;
    info_.duration = sim_->duration();
    info_.num_scans = sim_->num_emitted_scans();
    const double fix_rate = s.position_fix_rate;
    fix_noise_ = s.position_fix_noise;
    if (fix_rate > 0.0) {
      const double scan_rate = sim_->duration() > 0.0 ? static_cast<double>(sim_->num_scans()) / sim_->duration() : 10.0;
      fix_every_ = static_cast<std::size_t>(std::max(1.0, std::round(scan_rate / fix_rate)));
    }
    spdlog::info("{}; map {} points at {}; {:.0f} m of the route unmapped", info_.description, map.size(), map_path,
                 sim_->unmapped_length());
    return Status::ok();
  }

  std::unique_ptr<Simulator> sim_;
  std::unique_ptr<ImuGenerator> imu_;
  SourceInfo info_;
  std::size_t imu_index_ = 0, scan_index_ = 0, ref_index_ = 0;
  std::size_t fix_every_ = 0;  ///< a position fix with every this many reference poses (0: none)
  double fix_noise_ = 0.5;     ///< [m]
  std::optional<AuxMeasurement> pending_fix_;
};

}  // namespace tether::sim

TETHER_MODULE(tether::Source, tether::sim::SimSource, "sim", "0.1.0",
              "built-in simulator: indoor/campus/point-cloud worlds, kinect/mid360/vlp16/os128, IMU, scripted challenges")
