// The fuzz targets' input as a file, for readers that open a path.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

namespace tether::fuzz {

/// Writes the input to this process's own file ending in `extension` (one file per extension, so
/// that a target choosing the reader by extension gets the one it chose) and returns its path.
inline std::string as_file(const std::uint8_t* data, std::size_t size, const char* extension) {
  struct Files {
    std::map<std::string, std::string> paths;  // by extension
    ~Files() {
      for (const auto& entry : paths) std::remove(entry.second.c_str());
    }
  };
  static Files files;
  std::string& path = files.paths[extension];
  if (path.empty()) {
    path = (std::filesystem::temp_directory_path() / ("tether_fuzz_" + std::to_string(::getpid()) + extension)).string();
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return path;
}

}  // namespace tether::fuzz
