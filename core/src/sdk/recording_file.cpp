#include <tether/recording_file.hpp>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

namespace tether {

std::uint8_t* ByteBuffer::reset(std::size_t n) {
  if (n > capacity_) {
    // Grown by half at least: chunks that each come a little bigger than the last would otherwise
    // each get new memory, to be faulted in page by page.
    capacity_ = std::max(n, capacity_ + capacity_ / 2);
    bytes_.reset(new std::uint8_t[capacity_]);  // default-initialized: not zeroed
  }
  size_ = n;
  return bytes_.get();
}

RecordingFile::~RecordingFile() {
  if (fd_ >= 0) ::close(fd_);
}

RecordingFile::RecordingFile(RecordingFile&& other) noexcept
    : path_(std::move(other.path_)), fd_(std::exchange(other.fd_, -1)), size_(std::exchange(other.size_, 0)) {}

RecordingFile& RecordingFile::operator=(RecordingFile&& other) noexcept {
  if (this != &other) {
    RecordingFile gone(std::move(*this));
    path_ = std::move(other.path_);
    fd_ = std::exchange(other.fd_, -1);
    size_ = std::exchange(other.size_, 0);
  }
  return *this;
}

Result<RecordingFile> RecordingFile::open(const std::string& path) {
  RecordingFile file;
  file.path_ = path;
  file.fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (file.fd_ < 0) return Status::error(Status::Code::kNotFound, path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (fstat(file.fd_, &st) != 0) return Status::error(Status::Code::kIoError, path + ": cannot read: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    return Status::error(Status::Code::kIoError, path + (S_ISDIR(st.st_mode) ? ": a folder, not a file" : ": not a regular file"));
  file.size_ = static_cast<std::uint64_t>(st.st_size);
  posix_fadvise(file.fd_, 0, 0, POSIX_FADV_SEQUENTIAL);  // read ahead of us
  return file;
}

Status RecordingFile::read(std::uint64_t at, std::size_t n, std::uint8_t* out) const {
  if (at > size_ || n > size_ - at)
    return Status::error(Status::Code::kIoError, path_ + ": cannot read " + std::to_string(n) + " bytes at byte " +
                                                     std::to_string(at) + ": the file has " + std::to_string(size_));
  std::size_t done = 0;
  while (done < n) {
    const ssize_t got = ::pread(fd_, out + done, n - done, static_cast<off_t>(at + done));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0)
      return Status::error(Status::Code::kIoError, path_ + ": cannot read byte " + std::to_string(at + done) + ": " +
                                                       (got < 0 ? std::strerror(errno) : "the file ends there (cut short while read?)"));
    done += static_cast<std::size_t>(got);
  }
  return Status::ok();
}

}  // namespace tether
