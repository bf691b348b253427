// What the report tools share: a module created and configured the way the pipeline does it,
// and one way out on an error.
#pragma once

#include <tether/config.hpp>
#include <tether/engine/host.hpp>
#include <tether/status.hpp>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

namespace tether::reports {

/// Exit statuses, as the `tether` command line's: 1 a failure while running, 2 invalid input.
[[noreturn]] inline void fail(const std::string& what, int exit_code = 1) {
  std::fprintf(stderr, "error: %s\n", what.c_str());
  std::exit(exit_code);
}

/// Parses the command line; on --help prints it and exits 0, on a bad argument prints why and
/// exits 2 (CLI11's own codes are not the CLI's).
inline void parse_arguments(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    std::exit(app.exit(e) == 0 ? 0 : 2);
  }
}

/// Module `name` of `Interface`, created and configured as a pipeline stage
/// (ModuleHost::create_configured); exits with the host's or the module's message.
template <typename Interface>
std::shared_ptr<Interface> configured_module(const std::string& name, const Config& node, int num_threads = 1) {
  ModuleContext context;
  context.num_threads = num_threads;
  auto object = ModuleHost().create_configured<Interface>(name, node, context);
  if (!object) fail(object.status().to_string(), 2);
  return *object;
}

/// The same from a YAML text.
template <typename Interface>
std::shared_ptr<Interface> configured_module(const std::string& name, const std::string& yaml, int num_threads = 1) {
  return configured_module<Interface>(name, Config::parse(yaml, "<" + name + " settings>"), num_threads);
}

}  // namespace tether::reports
