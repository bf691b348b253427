// Helpers shared by the simulator tests.
#pragma once

#include "scenario.hpp"
#include "simulator.hpp"

#include <tether/config.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

#include <unistd.h>

namespace tether::sim::testing {

inline Scenario scenario_from(const std::string& yaml) { return parse_scenario(Config::parse(yaml, "test.yaml")); }

inline std::unique_ptr<Simulator> simulator_from(const std::string& yaml, int threads = 2) {
  Result<std::unique_ptr<Simulator>> sim = Simulator::create(scenario_from(yaml), threads);
  EXPECT_TRUE(sim.is_ok()) << sim.status().to_string();
  return sim ? std::move(sim.value()) : nullptr;
}

inline std::filesystem::path temp_root() {
  return std::filesystem::temp_directory_path() / ("tether_sim_test_" + std::to_string(::getpid()));
}

/// Removes this process's temp folders at exit.
struct TempCleanup {
  ~TempCleanup() {
    std::error_code ec;
    std::filesystem::remove_all(temp_root(), ec);
  }
};
inline const TempCleanup temp_cleanup;

/// A fresh folder in the temp area, removed first if it exists; per process, so that tests (and
/// test builds) running in parallel do not share one.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const std::filesystem::path dir = temp_root() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace tether::sim::testing
