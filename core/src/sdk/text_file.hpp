// Opening text files, walking their data lines and reporting a bad line, the same way for every
// text reader (not installed).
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

/// True for a line with nothing but blanks, or a `#` comment after them.
inline bool is_comment_or_blank(const std::string& line) {
  for (char c : line) {
    if (c == '#') return true;
    if (c != ' ' && c != '\t' && c != '\r' && c != '\n') return false;
  }
  return true;
}

/// The data lines of a text file, in order, each with its line number; blank lines and `#`
/// comments are passed over.
///   DataLines lines;
///   if (Status s = lines.open(path); !s) return s;
///   while (lines.next()) { ... if (bad) return lines.error("expected ..."); }
///   if (Status s = lines.finish(); !s) return s;  // a read error
class DataLines {
 public:
  Status open(const std::string& path) {
    path_ = path;
    return open_text(path, in_);
  }
  /// Moves to the next data line; false at the end of the file (or a read error: finish() says).
  bool next() {
    while (std::getline(in_, line_)) {
      ++number_;
      if (!is_comment_or_blank(line_)) return true;
    }
    return false;
  }
  const std::string& line() const { return line_; }
  int number() const { return number_; }
  const std::string& path() const { return path_; }
  /// A parse error at this line: path:line: reason.
  Status error(const std::string& reason) const { return line_error(path_, number_, reason); }
  /// After the last next(): ok, or the read error that ended the file early.
  Status finish() const {
    if (in_.bad()) return Status::error(Status::Code::kIoError, path_ + ": read error");
    return Status::ok();
  }

 private:
  std::string path_;
  std::ifstream in_;
  std::string line_;
  int number_ = 0;
};

}  // namespace tether::detail
