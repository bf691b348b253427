// Logging: tether and its modules log through spdlog's default logger, set up by the CLI.
#pragma once

#include <spdlog/spdlog.h>

#include <string>

namespace tether {

/// Sets the level from "trace", "debug", "info", "warn", "error", "off". False for an unknown word.
bool set_log_level(const std::string& level);

}  // namespace tether
