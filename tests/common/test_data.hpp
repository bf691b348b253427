// Where tests find their input files.
//
// tests/data/ travels with the repository (small files under permissive licences, with their
// LICENSE next to them). The larger real recordings live outside it, in the shared data folder
// (../shared/data next to the clone, or $TETHER_SHARED_DATA_DIR); a test that needs them starts
// with TETHER_SKIP_WITHOUT_SHARED_DATA(...) and is skipped, with one line saying what is
// missing, on a clone that has no such folder. Its executable carries the CTest label `data`.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <string>

#ifndef TETHER_SHARED_DATA_DIR
#define TETHER_SHARED_DATA_DIR "../shared/data"
#endif
#ifndef TETHER_TEST_DATA_DIR
#define TETHER_TEST_DATA_DIR "tests/data"
#endif

namespace tether::testing {

/// $TETHER_SHARED_DATA_DIR if set, else the folder the build was configured with.
inline std::string shared_data_dir() {
  const char* env = std::getenv("TETHER_SHARED_DATA_DIR");
  return env != nullptr && *env != '\0' ? std::string(env) : std::string(TETHER_SHARED_DATA_DIR);
}

/// `relative` inside the shared data folder.
inline std::string shared_data(const std::string& relative) { return shared_data_dir() + "/" + relative; }

/// `relative` inside the repository's tests/data/.
inline std::string test_data(const std::string& relative) { return std::string(TETHER_TEST_DATA_DIR) + "/" + relative; }

/// Empty when every one of `relatives` exists in the shared data folder; else one line naming
/// the first that does not and how to provide it.
inline std::string missing_shared_data(std::initializer_list<std::string> relatives) {
  for (const std::string& relative : relatives) {
    std::error_code ec;
    if (!std::filesystem::exists(shared_data(relative), ec)) {
      return "needs " + shared_data(relative) +
             " (real recordings kept outside the repository); set TETHER_SHARED_DATA_DIR to the folder that holds "
             "them";
    }
  }
  return {};
}

}  // namespace tether::testing

/// Skips the current test (or fixture SetUp) when any of the given paths, relative to the
/// shared data folder, is missing.
#define TETHER_SKIP_WITHOUT_SHARED_DATA(...)                                                        \
  do {                                                                                              \
    const std::string tether_missing_data_ = ::tether::testing::missing_shared_data({__VA_ARGS__}); \
    if (!tether_missing_data_.empty()) GTEST_SKIP() << tether_missing_data_;                        \
  } while (false)
