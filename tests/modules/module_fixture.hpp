// Creating and configuring in-tree modules the way the pipeline does.
#pragma once

#include <tether/engine/host.hpp>
#include <tether/params.hpp>

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace tether::test {

/// Creates module `name` of `Interface` and configures it with `node` (defaults filled in) and
/// `num_threads`. Returns the object, or the status of whatever failed.
template <typename Interface>
Result<std::shared_ptr<Interface>> make_configured(const std::string& name, const Config& node, const std::string& output_dir,
                                                   int num_threads) {
  ModuleContext context;
  context.output_dir = output_dir;
  context.num_threads = num_threads;
  return ModuleHost().create_configured<Interface>(name, node, context);
}

/// The same from a YAML text, on one thread.
template <typename Interface>
Result<std::shared_ptr<Interface>> make_configured(const std::string& name, const std::string& yaml,
                                                   const std::string& output_dir = "") {
  return make_configured<Interface>(name, Config::parse(yaml, "test.yaml"), output_dir, ModuleContext{}.num_threads);
}

class TempDir {
 public:
  TempDir() {
    path_ = std::filesystem::temp_directory_path() /
            ("tether_modules_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string path() const { return path_.string(); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  void write(const std::string& name, const std::string& content) const {
    const auto p = path_ / name;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << content;
  }

 private:
  static inline int counter_ = 0;
  std::filesystem::path path_;
};

}  // namespace tether::test
