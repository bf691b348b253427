// A text file written line by line, for sinks: each line goes to the kernel with write(2) as soon
// as it is complete, so that a SIGINT, SIGTERM, SIGKILL or crash of the process loses nothing
// already written (with `fsync`, a power loss neither, at a cost per line).
#pragma once

#include <tether/status.hpp>

#include <string>

namespace tether {

class LineFile {
 public:
  LineFile() = default;
  ~LineFile();
  LineFile(LineFile&& other) noexcept;
  LineFile& operator=(LineFile&& other) noexcept;
  LineFile(const LineFile&) = delete;
  LineFile& operator=(const LineFile&) = delete;

  /// Creates (or truncates) `path`; a relative path goes into `output_dir` when that is not empty
  /// (a run's --out), and missing parent folders are made. "-" is the process's stdout.
  static Result<LineFile> create(const std::string& path, const std::string& output_dir);

  /// Writes `line` and a newline, retried on EINTR; errors name the file. When the write fails
  /// part way (a full disk, the file-size limit), the file is cut back to its last complete line.
  Status write_line(std::string line, bool fsync = false);
  /// Closes it; an error names the file. Writing after closing is an error.
  Status close();

  /// The file written ("stdout" for "-").
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace tether
