#include <tether/line_file.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <utility>

namespace tether {

LineFile::~LineFile() {
  if (fd_ >= 0) ::close(fd_);
}

LineFile::LineFile(LineFile&& other) noexcept : path_(std::move(other.path_)), fd_(std::exchange(other.fd_, -1)) {}

LineFile& LineFile::operator=(LineFile&& other) noexcept {
  if (this != &other) {
    LineFile gone(std::move(*this));
    path_ = std::move(other.path_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

Result<LineFile> LineFile::create(const std::string& path, const std::string& output_dir) {
  LineFile file;
  if (path == "-") {
    file.path_ = "stdout";
    file.fd_ = ::dup(STDOUT_FILENO);
    if (file.fd_ < 0) return Status::error(Status::Code::kIoError, std::string("stdout: ") + std::strerror(errno));
    return file;
  }
  std::filesystem::path p(path);
  if (p.is_relative() && !output_dir.empty()) p = std::filesystem::path(output_dir) / p;
  std::error_code ec;
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path(), ec);
  file.path_ = p.string();
  file.fd_ = ::open(p.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (file.fd_ < 0)
    return Status::error(Status::Code::kIoError, file.path_ + ": cannot open for writing: " + std::strerror(errno));
  return file;
}

Status LineFile::write_line(std::string line, bool fsync) {
  if (fd_ < 0) return Status::error(Status::Code::kIoError, path_ + ": written after it was closed");
  line.push_back('\n');
  for (std::size_t done = 0; done < line.size();) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int error = errno;
      // A full disk or the file-size limit can take part of the line first: cut the file back to
      // its last complete line, so that what was written before stays readable (not stdout's).
      if (done > 0 && path_ != "stdout") {
        const off_t end = ::lseek(fd_, 0, SEEK_CUR);
        // The offset goes back too, so that a write after space was freed leaves no hole.
        const off_t kept = end - static_cast<off_t>(done);
        const bool cut = end >= static_cast<off_t>(done) && ::ftruncate(fd_, kept) == 0 && ::lseek(fd_, kept, SEEK_SET) == kept;
        (void)cut;  // the error below says the write failed either way
      }
      return Status::error(Status::Code::kIoError, path_ + ": write failed: " + std::strerror(error));
    }
    done += static_cast<std::size_t>(n);
  }
  if (fsync && ::fsync(fd_) != 0) return Status::error(Status::Code::kIoError, path_ + ": fsync failed: " + std::strerror(errno));
  return Status::ok();
}

Status LineFile::close() {
  if (fd_ < 0) return Status::ok();
  const int rc = ::close(fd_);
  fd_ = -1;
  if (rc != 0) return Status::error(Status::Code::kIoError, path_ + ": close failed: " + std::strerror(errno));
  return Status::ok();
}

}  // namespace tether
