// Reading big recordings (bags, MCAP files, pcaps) record by record, in the way that measured
// fastest: positional reads into buffers that are reused. Memory that a reader touches for the
// first time costs more than the copy that fills it (a page fault per 4 KiB, and zeroing when it
// is a std::vector), so a chunk read into the same buffer as the one before it costs only the
// copy; on this project's 2-core VM, reads into a reused buffer ran at 4-5 GB/s, the same bytes
// through a fresh mapping of the file at 1.1 GB/s.
#pragma once

#include <tether/status.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace tether {

/// Bytes that keep their capacity and are not zeroed: a buffer that is filled whole (a record
/// read, a chunk decompressed) every time.
class ByteBuffer {
 public:
  /// Makes it `n` bytes long, their contents unspecified, and returns them.
  std::uint8_t* reset(std::size_t n);
  std::uint8_t* data() { return bytes_.get(); }
  const std::uint8_t* data() const { return bytes_.get(); }
  std::size_t size() const { return size_; }

 private:
  std::unique_ptr<std::uint8_t[]> bytes_;
  std::size_t size_ = 0, capacity_ = 0;
};

/// A file opened for positional reads.
class RecordingFile {
 public:
  RecordingFile() = default;
  ~RecordingFile();
  RecordingFile(RecordingFile&& other) noexcept;
  RecordingFile& operator=(RecordingFile&& other) noexcept;
  RecordingFile(const RecordingFile&) = delete;
  RecordingFile& operator=(const RecordingFile&) = delete;

  /// kNotFound when it cannot be opened, kIoError when it is not a regular file.
  static Result<RecordingFile> open(const std::string& path);

  const std::string& path() const { return path_; }
  std::uint64_t size() const { return size_; }

  /// Reads `n` bytes at byte `at` into `out`; an error (kIoError, naming the file and the offset)
  /// when the file holds fewer or the read fails.
  Status read(std::uint64_t at, std::size_t n, std::uint8_t* out) const;
  /// The same into `buffer`, resized to `n`.
  Status read(std::uint64_t at, std::size_t n, ByteBuffer& buffer) const { return read(at, n, buffer.reset(n)); }

 private:
  std::string path_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

}  // namespace tether
