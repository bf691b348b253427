// Running a pipeline YAML (as a test's string) through check_pipeline and run_pipeline.
#pragma once

#include <tether/engine/host.hpp>
#include <tether/engine/pipeline.hpp>

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace tether::test {

/// A folder name under the system's temp folder, unique to this process.
inline std::string temp_dir(const std::string& prefix, const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("tether_" + prefix + "_" + name + "_" + std::to_string(::getpid()))).string();
}

/// Checks `yaml` (every problem is a test failure) and runs it with its output in `out`.
inline Result<RunSummary> run_yaml(const std::string& yaml, const std::string& out) {
  const Config pipeline = Config::parse(yaml, std::string(TETHER_SOURCE_DIR) + "/config/test_pipeline.yaml");
  ModuleHost host;
  for (const auto& problem : check_pipeline(pipeline, host)) ADD_FAILURE() << problem.to_string();
  RunOptions options;
  options.output_dir = out;
  return run_pipeline(pipeline, host, options);
}

}  // namespace tether::test
