// tether: the command line of the tether localization framework.
#include "commands.hpp"

#include <tether/config.hpp>

#include <tether/log.hpp>
#include <tether/version.hpp>

#include <spdlog/sinks/stdout_color_sinks.h>

#include <filesystem>
#include <iostream>
#include <new>

namespace tether::cli {

std::vector<CommandAdder>& command_registry() {
  static std::vector<CommandAdder> registry;
  return registry;
}

std::string default_pipeline_path() {
  namespace fs = std::filesystem;
  const fs::path source = fs::path(TETHER_SOURCE_CONFIG_DIR) / "demo.yaml";
  const fs::path installed = fs::path(TETHER_INSTALL_CONFIG_DIR) / "demo.yaml";
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  const fs::path relative = exe.parent_path() / ".." / "share" / "tether" / "config" / "demo.yaml";
  // An installed binary prefers the config installed beside it.
  if (!ec && fs::exists(relative) && !fs::exists(exe.parent_path() / ".." / "CMakeCache.txt"))
    return relative.lexically_normal().string();
  if (fs::exists(source)) return source.string();
  if (fs::exists(installed)) return installed.string();
  return source.string();
}

}  // namespace tether::cli

int main(int argc, char** argv) {
  using namespace tether::cli;
  auto logger = spdlog::stderr_color_mt("tether");
  logger->set_pattern("%^[%l]%$ %v");
  spdlog::set_default_logger(logger);

  CLI::App app{"tether: tightly coupled range-inertial localization on a 3D prior map"};
  app.set_version_flag("--version", std::string("tether ") + TETHER_VERSION_STRING);
  app.require_subcommand(1);
  app.fallthrough(true);  // global options (--log-level) may also follow the subcommand
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")->capture_default_str();

  std::function<int()> body;
  for (CommandAdder adder : command_registry()) adder(app, body);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitInvalid;
  }
  if (!tether::set_log_level(log_level)) {
    std::cerr << "tether: --log-level: unknown level '" << log_level << "' (trace, debug, info, warn, error, off)\n";
    return kExitInvalid;
  }
  if (!body) return kExitInvalid;
  try {
    return body();
  } catch (const std::bad_alloc&) {
    // Wherever the memory ran out (the readers name the file themselves when it is theirs).
    std::cerr << "tether: out of memory: the data or the map need more than this process may take "
                 "(ulimit -v, the cgroup's memory.max)\n";
    return kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "tether: " << e.what() << "\n";
    return kExitFailure;
  }
}
