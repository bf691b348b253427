// sink/mcap's failures name the file: an output folder it may not write (configure fails), a full
// disk (/dev/full: a write fails), a bad key. And a small recording is a whole MCAP file (magic at
// both ends) whose size the chunks and the summary account for.
#include "modules/module_fixture.hpp"

#include <tether/sink.hpp>

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>

namespace tether {
namespace {

using test::make_configured;
using test::TempDir;

/// Runs `body` in a child process and returns what it wrote to its pipe.
std::string in_child(const std::function<std::string()>& body) {
  int fds[2];
  if (::pipe(fds) != 0) return "pipe failed";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    const std::string out = body();
    for (std::size_t done = 0; done < out.size();) {
      const ssize_t n = ::write(fds[1], out.data() + done, out.size() - done);
      if (n <= 0) ::_exit(4);
      done += static_cast<std::size_t>(n);
    }
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string out;
  char buffer[4096];
  for (ssize_t n; (n = ::read(fds[0], buffer, sizeof(buffer))) > 0;) out.append(buffer, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the child did not exit cleanly";
  return out;
}

FrameOutput frame(int i) {
  FrameOutput f;
  f.index = static_cast<std::uint64_t>(i);
  f.stamp = 100.0 + 0.1 * i;
  f.T_world_imu.translation() = Vector3(i, 2.0 * i, -0.5 * i);
  f.status = TrackingStatus::kTrackingOnMap;
  auto cloud = std::make_shared<PointCloud>();
  for (int k = 0; k < 200; ++k) cloud->points.emplace_back(0.01f * k, 0.02f * k, 1.0f);
  f.cloud = cloud;
  f.num_points = cloud->size();
  return f;
}

// As root no mode stops a write: the child takes `nobody`'s identity, as resource_limits_test does.
TEST(McapSinkErrors, AReadOnlyOutputFolderFailsConfigureNamingTheFile) {
  TempDir dir;
  ::chmod(dir.path().c_str(), 0755);
  const std::string locked = dir.file("locked");
  std::filesystem::create_directories(locked);
  ::chmod(locked.c_str(), 0555);
  const std::string message = in_child([&] {
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) return std::string("setuid failed");
    auto sink = make_configured<Sink>("mcap", "path: run.mcap\n", locked);
    return sink ? std::string("configured") : sink.status().message();
  });
  ::chmod(locked.c_str(), 0755);
  EXPECT_NE(message.find("path: " + locked + "/run.mcap: cannot create: Permission denied"), std::string::npos) << message;
  EXPECT_FALSE(std::filesystem::exists(locked + "/run.mcap"));
}

// The schemas go to the file when it is configured (a few KiB, past stdio's buffer): the first
// call that fails may be configure() or a frame's write(); either names the file.
TEST(McapSinkErrors, AFullDiskFailsNamingTheFile) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this system";
  auto sink = make_configured<Sink>("mcap", "path: /dev/full\nchunk_size: 1024\n");
  Status status = sink ? Status::ok() : sink.status();
  int frames = 0;
  for (; status && frames < 100; ++frames) status = (*sink)->write(frame(frames + 1));
  if (status) status = (*sink)->finish();
  ASSERT_FALSE(status) << "100 frames written to /dev/full";
  EXPECT_NE(status.message().find("/dev/full: write failed"), std::string::npos) << status.message();
  EXPECT_NE(status.message().find(std::strerror(ENOSPC)), std::string::npos) << status.message();
  EXPECT_LE(frames, 2) << "a frame's scan alone is over a 1 KiB chunk: the first chunk fails";
  if (sink) {
    EXPECT_FALSE((*sink)->ok());
  }
  std::cout << "after " << frames << " frames: " << status.message() << "\n";
}

// A file-size limit stands for a disk that fills during the run: configure() succeeds, a later
// frame's write() fails naming the file, and the sink says it is not ok any more.
TEST(McapSinkErrors, ADiskThatFillsDuringTheRunFailsAWriteNamingTheFile) {
  TempDir dir;
  const std::string path = dir.file("run.mcap");
  constexpr rlim_t kLimit = 64 * 1024;
  const std::string result = in_child([&] {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{kLimit, kLimit};
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) return std::string("setrlimit failed");
    auto sink = make_configured<Sink>("mcap", "chunk_size: 4096\n", dir.path());
    if (!sink) return "configure: " + sink.status().message();
    for (int i = 1; i <= 1000; ++i) {
      const Status status = (*sink)->write(frame(i));
      if (!status) return std::to_string(i - 1) + "\n" + ((*sink)->ok() ? "ok" : "not ok") + "\n" + status.message();
    }
    return std::string("no error");
  });
  const std::size_t first = result.find('\n'), second = result.find('\n', first + 1);
  ASSERT_NE(second, std::string::npos) << result;
  const int written = std::stoi(result.substr(0, first));
  EXPECT_EQ(result.substr(first + 1, second - first - 1), "not ok");
  const std::string message = result.substr(second + 1);
  EXPECT_NE(message.find(path + ": write failed"), std::string::npos) << message;
  EXPECT_NE(message.find(std::strerror(EFBIG)), std::string::npos) << message;
  EXPECT_GT(written, 5);  // a frame is ~3.5 kB of JSON, 64 KiB hold more than 5
  EXPECT_LE(std::filesystem::file_size(path), kLimit);
  std::cout << "after " << written << " frames: " << message << "\n";
}

TEST(McapSinkErrors, ABadCompressionNamesTheKey) {
  TempDir dir;
  auto sink = make_configured<Sink>("mcap", "compression: bz2\n", dir.path());
  ASSERT_FALSE(sink);
  EXPECT_NE(sink.status().message().find("compression"), std::string::npos) << sink.status().message();
  EXPECT_NE(sink.status().message().find("bz2"), std::string::npos) << sink.status().message();
}

TEST(McapSinkErrors, ASmallRecordingIsAWholeFileInTheOutputFolder) {
  TempDir dir;
  auto sink = make_configured<Sink>("mcap", "path: sub/rec.mcap\ncompression: none\n", dir.path());
  ASSERT_TRUE(sink) << sink.status().message();
  EXPECT_TRUE((*sink)->wants_map());
  auto map = std::make_shared<PointCloud>();
  for (int k = 0; k < 1000; ++k) map->points.emplace_back(0.05f * k, 0.0f, 0.0f);  // 0.2 m voxels: 250
  ASSERT_TRUE((*sink)->set_map(map));
  for (int i = 1; i <= 5; ++i) ASSERT_TRUE((*sink)->write(frame(i)));
  ASSERT_TRUE((*sink)->finish());
  std::ifstream in(dir.file("sub/rec.mcap"), std::ios::binary);
  ASSERT_TRUE(in);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string magic("\x89MCAP0\r\n", 8);
  ASSERT_GT(bytes.size(), 16u);
  EXPECT_EQ(bytes.substr(0, 8), magic);
  EXPECT_EQ(bytes.substr(bytes.size() - 8), magic);
  // Uncompressed: the JSON is in the file as written.
  EXPECT_NE(bytes.find("\"frame_id\":\"map\""), std::string::npos);
  EXPECT_NE(bytes.find("foxglove.PointCloud"), std::string::npos);
}

}  // namespace
}  // namespace tether
