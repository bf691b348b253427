// tether inspect PATH: what a recording holds (streams, types, counts, rates, time span, point
// fields and their time convention) and the `source:` block that reads it. Every source module
// on the search path is asked in turn (Source::inspect); the first that knows the format answers.
// A single point cloud (.pcd, .ply, KITTI .bin), trajectory (.tum, .kitti) or IMU file (.csv) is
// read with tether's own readers: its size, fields and span, or the reader's error.
#include "commands.hpp"

#include <tether/engine/host.hpp>
#include <tether/io.hpp>
#include <tether/source.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

namespace tether::cli {
namespace {

namespace fs = std::filesystem;

struct InspectOptions {
  std::string path;
  bool json = false;
};

std::string size_text(std::uint64_t bytes) {
  char b[32];
  if (bytes >= (1ull << 30)) {
    std::snprintf(b, sizeof(b), "%.2f GiB", static_cast<double>(bytes) / (1ull << 30));
  } else if (bytes >= (1ull << 20)) {
    std::snprintf(b, sizeof(b), "%.1f MiB", static_cast<double>(bytes) / (1ull << 20));
  } else {
    std::snprintf(b, sizeof(b), "%.1f KiB", static_cast<double>(bytes) / 1024.0);
  }
  return b;
}

/// Messages per second over the stream's span; 0 when it cannot be told.
double rate_of(const StreamSummary& s) {
  if (!s.first || !s.last || s.count < 2 || !(*s.last > *s.first)) return 0.0;
  return static_cast<double>(s.count - 1) / (*s.last - *s.first);
}

void print_text(const std::string& module, const std::string& path, const RecordingSummary& summary) {
  double first = 0.0, last = 0.0;
  bool any = false;
  for (const StreamSummary& s : summary.streams) {
    if (!s.first || !s.last) continue;
    first = any ? std::min(first, *s.first) : *s.first;
    last = any ? std::max(last, *s.last) : *s.last;
    any = true;
  }
  std::printf("%s\n  %s, %s, read by source/%s\n", path.c_str(), summary.format.c_str(), size_text(summary.bytes).c_str(),
              module.c_str());
  if (any) std::printf("  %.3f s of data, stamps %.9f .. %.9f\n", last - first, first, last);

  std::size_t name_width = 6, type_width = 4;
  for (const StreamSummary& s : summary.streams) {
    name_width = std::max(name_width, s.name.size());
    type_width = std::max(type_width, s.type.size());
  }
  const int nw = static_cast<int>(name_width), tw = static_cast<int>(type_width);
  std::printf("\n  %-*s  %-*s  %9s  %9s  %s\n", nw, "stream", tw, "type", "count", "rate", "first .. last [s]");
  for (const StreamSummary& s : summary.streams) {
    const double rate = rate_of(s);
    char rate_text[32] = "-";
    if (rate > 0) std::snprintf(rate_text, sizeof(rate_text), "%.2f Hz", rate);
    char span[64] = "-";
    if (s.first && s.last) std::snprintf(span, sizeof(span), "%.3f .. %.3f", *s.first, *s.last);
    std::printf("  %-*s  %-*s  %9zu  %9s  %s\n", nw, s.name.c_str(), tw, s.type.c_str(), s.count, rate_text, span);
    for (const std::string& d : s.details) std::printf("  %-*s    %s\n", nw, "", d.c_str());
  }
  if (!summary.notes.empty()) {
    std::printf("\nnotes:\n");
    for (const std::string& n : summary.notes) std::printf("  - %s\n", n.c_str());
  }
  if (!summary.source_yaml.empty()) {
    std::printf("\nto read it, in a pipeline:\n");
    std::string block = summary.source_yaml;
    if (!block.empty() && block.back() != '\n') block += '\n';
    std::size_t start = 0;
    while (start < block.size()) {
      const std::size_t end = block.find('\n', start);
      std::printf("  %s\n", block.substr(start, end - start).c_str());
      start = end + 1;
    }
  }
}

void print_json(const std::string& module, const std::string& path, const RecordingSummary& summary) {
  nlohmann::json streams = nlohmann::json::array();
  for (const StreamSummary& s : summary.streams) {
    nlohmann::json j = {{"name", s.name}, {"type", s.type}, {"count", s.count}, {"details", s.details}};
    j["first"] = s.first ? nlohmann::json(*s.first) : nlohmann::json(nullptr);
    j["last"] = s.last ? nlohmann::json(*s.last) : nlohmann::json(nullptr);
    const double rate = rate_of(s);
    j["rate_hz"] = rate > 0 ? nlohmann::json(rate) : nlohmann::json(nullptr);
    streams.push_back(std::move(j));
  }
  const nlohmann::json out = {
      {"path", path},       {"module", module},       {"format", summary.format},          {"bytes", summary.bytes},
      {"streams", streams}, {"notes", summary.notes}, {"source_yaml", summary.source_yaml}};
  std::cout << out.dump(2) << "\n";
}

std::string extension_of(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

// A file that tether's own readers read (not a recording): -1 when `path` is none of them.
int inspect_file(const std::string& path, bool json) {
  const std::string e = extension_of(path);
  nlohmann::json out = {{"path", path}};
  if (e == ".pcd" || e == ".ply" || e == ".bin") {
    CloudReadReport report;
    Result<PointCloud> cloud = read_point_cloud(path, &report);
    if (!cloud) {
      std::cerr << "tether inspect: " << cloud.status().message() << "\n";
      return kExitInvalid;
    }
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(0.0f), hi = lo;
    if (!cloud->empty()) {
      lo = hi = cloud->points.front();
      for (const Eigen::Vector3f& p : cloud->points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    }
    out["kind"] = "point cloud";
    out["points"] = cloud->size();
    out["fields"] = report.fields;
    out["dropped_non_finite"] = report.dropped_non_finite;
    out["min"] = {lo.x(), lo.y(), lo.z()};
    out["max"] = {hi.x(), hi.y(), hi.z()};
    if (json) {
      std::cout << out.dump(2) << "\n";
    } else {
      std::string fields;
      for (const std::string& f : report.fields) fields += (fields.empty() ? "" : " ") + f;
      std::printf("%s\n  point cloud: %zu points (fields %s), %zu non-finite dropped\n  x %.3f .. %.3f, y %.3f .. %.3f, z %.3f .. %.3f m\n",
                  path.c_str(), cloud->size(), fields.c_str(), report.dropped_non_finite, lo.x(), hi.x(), lo.y(), hi.y(),
                  lo.z(), hi.z());
    }
    return kExitOk;
  }
  if (e == ".tum" || e == ".csv") {
    std::size_t count = 0;
    double first = 0.0, last = 0.0;
    if (e == ".tum") {
      Result<std::vector<ReferencePose>> poses = read_tum(path);
      if (!poses) {
        std::cerr << "tether inspect: " << poses.status().message() << "\n";
        return kExitInvalid;
      }
      count = poses->size();
      if (count) first = poses->front().stamp, last = poses->back().stamp;
      out["kind"] = "trajectory (TUM)";
    } else {
      Result<std::vector<ImuSample>> imu = read_imu_csv(path);
      if (!imu) {
        std::cerr << "tether inspect: " << imu.status().message() << "\n";
        return kExitInvalid;
      }
      count = imu->size();
      if (count) first = imu->front().stamp, last = imu->back().stamp;
      out["kind"] = "IMU (CSV)";
    }
    out["count"] = count;
    out["first"] = first;
    out["last"] = last;
    if (json) {
      std::cout << out.dump(2) << "\n";
    } else {
      std::printf("%s\n  %s: %zu entries, stamps %.9f .. %.9f (%.3f s)\n", path.c_str(), out["kind"].get<std::string>().c_str(),
                  count, first, last, last - first);
    }
    return kExitOk;
  }
  return -1;
}

int inspect_main(const InspectOptions& options) {
  std::error_code ec;
  if (!fs::exists(options.path, ec)) {
    std::cerr << "tether inspect: " << options.path << ": no such file or folder\n";
    return kExitInvalid;
  }
  if (fs::is_regular_file(options.path, ec)) {
    if (const int status = inspect_file(options.path, options.json); status >= 0) return status;
  }
  ModuleHost host;
  std::vector<ModuleInfo> modules = host.discover();
  modules.erase(std::remove_if(modules.begin(), modules.end(), [](const ModuleInfo& m) { return m.kind != ModuleKind::kSource; }),
                modules.end());
  std::string tried;
  for (const ModuleInfo& module : modules) {
    Result<std::shared_ptr<Source>> source = host.create_from_file<Source>(module.path);
    if (!source) continue;
    RecordingSummary summary;
    const Status status = (*source)->inspect(options.path, summary);
    if (status.code() == Status::Code::kUnsupported) {
      tried += (tried.empty() ? "" : ", ") + module.name;
      continue;
    }
    if (!status) {
      std::cerr << "tether inspect: source/" << module.name << ": " << status.message() << "\n";
      return kExitInvalid;
    }
    if (options.json) {
      print_json(module.name, options.path, summary);
    } else {
      print_text(module.name, options.path, summary);
    }
    return kExitOk;
  }
  std::cerr << "tether inspect: " << options.path
            << ": not a recording that a source module reads (asked: " << (tried.empty() ? "no source module found" : tried)
            << ")\n";
  return kExitInvalid;
}

void add_inspect_command(CLI::App& app, std::function<int()>& body) {
  auto options = std::make_shared<InspectOptions>();
  CLI::App* sub = app.add_subcommand(
      "inspect",
      "Describe a recording (ROS 1 or 2 bag, MCAP, dataset folder...) and print the source block that reads it, or a point "
      "cloud, trajectory or IMU file");
  sub->add_option("path", options->path, "a file or folder")->required();
  sub->add_flag("--json", options->json, "print JSON instead of text");
  sub->callback([options, &body] { body = [options] { return inspect_main(*options); }; });
}

}  // namespace
TETHER_REGISTER_COMMAND(add_inspect_command);
}  // namespace tether::cli
