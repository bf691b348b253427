// Fuzzes the simulator's scenario YAML (source/sim parse_scenario): a scenario is either parsed
// and valid, or refused with a ConfigError naming the key.
#include "scenario.hpp"

#include <tether/config.hpp>

#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const tether::Config root = tether::Config::parse(text, "fuzz.yaml");
    const tether::sim::Scenario scenario = tether::sim::parse_scenario(root);
    (void)scenario;
  } catch (const tether::ConfigError&) {
  }
  return 0;
}
