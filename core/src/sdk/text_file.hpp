// Opening text files and reporting a bad line, the same way for every text reader (not installed).
#pragma once

#include <tether/status.hpp>

#include <filesystem>
#include <fstream>
#include <string>

namespace tether::detail {

/// A parse error at `path`:`line`.
inline Status line_error(const std::string& path, int line, const std::string& reason) {
  return Status::error(Status::Code::kParseError, path + ":" + std::to_string(line) + ": " + reason);
}

/// Opens `path` for reading, or says why it cannot be (missing, a folder, unreadable).
inline Status open_text(const std::string& path, std::ifstream& in) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Status::error(Status::Code::kNotFound, path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) return Status::error(Status::Code::kIoError, path + ": is a folder, not a file");
  in.open(path);
  if (!in) return Status::error(Status::Code::kIoError, path + ": cannot open for reading");
  return Status::ok();
}

}  // namespace tether::detail
