// Fuzzes a pipeline file as `tether check` reads it: load_pipeline (YAML, the map of sections),
// then check_pipeline against a module host with an empty search path. Every core section
// (extrinsics, estimator, initialization, map, ...) is validated against its parameter table; a
// module section gets as far as its shape and its module's name, which no module answers (the
// modules are shared libraries that a fuzzer built from the pipeline's sources does not load).
#include "fuzz_file.hpp"

#include <tether/engine/pipeline.hpp>
#include <tether/log.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool quiet = [] {
    spdlog::set_level(spdlog::level::off);
    return true;
  }();
  (void)quiet;
  static const tether::ModuleHost host{std::vector<std::string>{}};
  const std::string path = tether::fuzz::as_file(data, size, ".yaml");
  std::vector<tether::Diagnostic> problems;
  auto pipeline = tether::load_pipeline(path, {}, problems);
  if (!pipeline) {
    if (problems.empty()) std::abort();  // a refused file says why
    return 0;
  }
  std::vector<tether::Diagnostic> found = tether::check_pipeline(*pipeline, host);
  (void)found;
  return 0;
}
