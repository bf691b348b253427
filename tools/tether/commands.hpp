// Subcommands of the `tether` CLI. Each cmd_<name>.cpp defines one and registers it with
// TETHER_REGISTER_COMMAND, so that adding a command touches no other file.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace tether::cli {

/// Exit statuses shared by every subcommand.
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,  ///< the command ran and failed (a broken source, an I/O error)
  kExitInvalid = 2,  ///< the input is invalid (a pipeline that does not check, bad arguments)
};

/// Adds a subcommand to `app`. When the subcommand is selected, the adder stores its body in
/// `body`; main() runs it after parsing and exits with what it returns.
using CommandAdder = void (*)(CLI::App& app, std::function<int()>& body);

/// The registry of subcommands, in registration order.
std::vector<CommandAdder>& command_registry();

struct CommandRegistrar {
  explicit CommandRegistrar(CommandAdder adder) { command_registry().push_back(adder); }
};

/// The pipeline run by `tether run` with no argument: config/demo.yaml, from the source tree
/// when run from a build tree, else from the installed config folder.
std::string default_pipeline_path();


}  // namespace tether::cli

#define TETHER_REGISTER_COMMAND(adder) static const ::tether::cli::CommandRegistrar tether_command_registrar_##adder(&adder)
