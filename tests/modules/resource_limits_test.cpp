// Resource limits are errors, not crashes: an output folder that cannot be written, a file-size
// limit (a full disk) reached while writing a trajectory, and a map larger than the memory the
// process may take. Each case runs in a child process that sets the limit on itself alone.
#include "module_fixture.hpp"

#include <tether/dataset_writer.hpp>
#include <tether/io.hpp>
#include <tether/line_file.hpp>
#include <tether/sink.hpp>
#include <tether/source.hpp>

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

// AddressSanitizer and ThreadSanitizer reserve terabytes of address space: RLIMIT_AS cannot apply.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TETHER_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define TETHER_TEST_ASAN 1
#endif
#endif

namespace tether {
namespace {

using test::make_configured;
using test::TempDir;

/// Runs `body` in a child process and returns what it wrote to its pipe; fails the test when the
/// child did not exit normally with status 0 (a crash, a signal).
std::string in_child(const std::function<std::string()>& body) {
  int fds[2];
  if (::pipe(fds) != 0) {
    ADD_FAILURE() << "pipe failed";
    return {};
  }
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    std::string out;
    try {
      out = body();
    } catch (...) {
      ::_exit(3);
    }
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
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << "the child " << (WIFSIGNALED(status) ? "died of signal " + std::to_string(WTERMSIG(status)) : "exited with an error");
  return out;
}

/// A folder this process cannot write: mode 0555, and in the child, when run as root (whom no
/// mode stops), the identity of `nobody`.
void become_unprivileged() {
  if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) ::_exit(5);
}

FrameOutput frame(int i) {
  FrameOutput f;
  f.index = static_cast<std::uint64_t>(i);
  f.stamp = 100.0 + 0.1 * i;
  f.T_world_imu.translation() = Vector3(i, 2.0 * i, -0.5 * i);
  f.status = TrackingStatus::kTrackingOnMap;
  return f;
}

class ReadOnlyFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    ::chmod(dir_.path().c_str(), 0755);  // nobody may enter the folder above
    std::filesystem::create_directories(locked_);
    ::chmod(locked_.c_str(), 0555);
  }
  void TearDown() override { ::chmod(locked_.c_str(), 0755); }
  TempDir dir_;
  std::string locked_ = dir_.file("locked");
};

TEST_F(ReadOnlyFolder, TrajectoryAndJsonlSinksNameThePath) {
  for (const char* module : {"trajectory", "jsonl"}) {
    const std::string message = in_child([&] {
      become_unprivileged();
      auto sink = make_configured<Sink>(module, "path: out.txt\n", locked_);
      return sink ? std::string("configured") : sink.status().message();
    });
    EXPECT_NE(message.find(locked_ + "/out.txt: cannot open for writing"), std::string::npos) << module << ": " << message;
  }
}

TEST_F(ReadOnlyFolder, DatasetWriterNamesThePath) {
  const std::string message = in_child([&] {
    become_unprivileged();
    DatasetWriter writer;
    Status status = writer.open(locked_ + "/dataset", DatasetMetadata{});
    return status ? std::string("opened") : status.message();
  });
  EXPECT_NE(message.find(locked_ + "/dataset"), std::string::npos) << message;
  EXPECT_NE(message.find("cannot create the folder"), std::string::npos) << message;
}

// `tether sim --out` into a folder it cannot create: exit status 1 and the path on stderr.
TEST_F(ReadOnlyFolder, SimOutNamesThePath) {
  const std::string out = locked_ + "/dataset";
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    ::dup2(fds[1], STDERR_FILENO);
    ::dup2(fds[1], STDOUT_FILENO);
    become_unprivileged();
    const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
    ::execl(tether.c_str(), "tether", "sim", "outdoor_01", "--duration", "0.2", "--threads", "1", "--no-progress", "--out",
            out.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[1]);
  std::string output;
  char buffer[4096];
  for (ssize_t n; (n = ::read(fds[0], buffer, sizeof(buffer))) > 0;) output.append(buffer, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << output;
  EXPECT_EQ(WEXITSTATUS(status), 1) << output;
  EXPECT_NE(output.find(out), std::string::npos) << output;
  EXPECT_FALSE(std::filesystem::exists(out));
}

// A file-size limit stands for a full disk: write(2) takes what fits, then fails (EFBIG with
// SIGXFSZ ignored, as ENOSPC would). The error names the file, and every pose before it reads back.
TEST(FileSizeLimit, TheTrajectoryStopsWithAnErrorAndItsCompleteLinesReadBack) {
  TempDir dir;
  const std::string path = dir.file("out.tum");
  constexpr rlim_t kLimit = 1000;
  const std::string result = in_child([&] {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{kLimit, kLimit};
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) return std::string("setrlimit failed");
    auto sink = make_configured<Sink>("trajectory", "path: out.tum\n", dir.path());
    if (!sink) return "configure: " + sink.status().message();
    for (int i = 1; i <= 1000; ++i) {
      Status status = (*sink)->write(frame(i));
      if (!status) return std::to_string(i - 1) + "\n" + status.message();
    }
    return std::string("no error");
  });
  const std::size_t newline = result.find('\n');
  ASSERT_NE(newline, std::string::npos) << result;
  const int written = std::stoi(result.substr(0, newline));
  const std::string message = result.substr(newline + 1);
  EXPECT_NE(message.find(path + ": write failed"), std::string::npos) << message;
  EXPECT_GT(written, 5);
  EXPECT_LE(std::filesystem::file_size(path), kLimit);
  auto poses = read_tum(path);
  ASSERT_TRUE(poses) << poses.status().message();
  EXPECT_EQ(poses->size(), static_cast<std::size_t>(written));
  EXPECT_NEAR(poses->back().stamp, frame(written).stamp, 1e-9);
}

TEST(FileSizeLimit, ALineFileCutsAPartLineBack) {
  TempDir dir;
  const std::string path = dir.file("lines.txt");
  const std::string message = in_child([&] {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{25, 25};
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) return std::string("setrlimit failed");
    auto file = LineFile::create(path, "");
    if (!file) return file.status().message();
    for (int i = 0; i < 10; ++i) {
      Status status = file->write_line("line " + std::to_string(i) + " ####");  // 12 bytes with the newline
      if (!status) return status.message();
    }
    return std::string("no error");
  });
  EXPECT_NE(message.find(path + ": write failed"), std::string::npos) << message;
  std::ifstream in(path, std::ios::binary);
  const std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(content, "line 0 ####\nline 1 ####\n");  // the third line's first byte is gone again
}

// A dataset written until the file-size limit: a scan too large for it is an error naming its
// PCD, which is removed again; the text files stop at their last whole line. The dataset source
// reads the folder back, every event written before the errors included.
TEST(FileSizeLimit, ADatasetStopsAtWholeLinesAndWholeScans) {
  TempDir dir;
  const std::string data = dir.file("dataset");
  constexpr rlim_t kLimit = 20000;
  const std::string result = in_child([&] {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{kLimit, kLimit};
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) return std::string("setrlimit failed");
    DatasetWriter writer;
    if (Status s = writer.open(data, DatasetMetadata{}); !s) return "open: " + s.message();
    std::string messages;
    for (int k = 0; k < 1000; ++k) {
      const double t = 0.1 * k;
      for (int i = 0; i < 10; ++i) {
        ImuSample imu;
        imu.stamp = t + 0.01 * i;
        imu.acc = Vector3(0.1 * i, 0.0, 9.81);
        if (Status s = writer.write(imu); !s) return messages + "imu " + std::to_string(writer.num_imu()) + "\n" + s.message();
      }
      auto cloud = std::make_shared<PointCloud>();
      cloud->stamp = t + 0.095;
      // Scan 3 takes 2000 points (24 kB: over the limit), the others 100.
      for (int i = 0; i < (k == 3 ? 2000 : 100); ++i) cloud->points.emplace_back(1.0f + 0.01f * i, 2.0f, 0.5f);
      Scan scan;
      scan.cloud = cloud;
      if (Status s = writer.write(Event(scan)); !s) {
        const bool left = std::filesystem::exists(data + "/scans/000003.pcd");
        messages += "scan " + std::to_string(writer.num_scans()) + (left ? " left" : " removed") + "\n" + s.message() + "\n";
      }
      ReferencePose pose;
      pose.stamp = t + 0.095;
      pose.T_world_imu.translation() = Vector3(k, 0.0, 0.0);
      if (Status s = writer.write(pose); !s) return messages + "pose " + std::to_string(writer.num_poses()) + "\n" + s.message();
    }
    return messages + "no error";
  });
  // The scan's error first, then the IMU file's (the largest text file) ends the writing.
  std::istringstream lines(result);
  std::string scan_head, scan_message, imu_head, imu_message;
  std::getline(lines, scan_head);
  std::getline(lines, scan_message);
  std::getline(lines, imu_head);
  std::getline(lines, imu_message);
  EXPECT_EQ(scan_head, "scan 3 removed") << result;
  EXPECT_NE(scan_message.find(data + "/scans/000003.pcd: write failed: File too large"), std::string::npos) << result;
  ASSERT_EQ(imu_head.rfind("imu ", 0), 0u) << result;
  EXPECT_NE(imu_message.find(data + "/imu.csv: write failed: File too large"), std::string::npos) << result;
  const std::size_t imu_written = std::stoul(imu_head.substr(4));
  EXPECT_GT(imu_written, 100u);
  EXPECT_LE(std::filesystem::file_size(data + "/imu.csv"), kLimit);
  // The next scan took scan 3's number.
  std::size_t pcd_files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(data + "/scans")) pcd_files += entry.path().extension() == ".pcd";

  // Read back: every IMU sample written, and one scan and pose per 10 of them but scan 3's.
  auto source = make_configured<Source>("dataset", "path: " + data + "\n");
  ASSERT_TRUE(source) << source.status().message();
  std::size_t imus = 0, scans = 0, poses = 0;
  double last_imu = -1.0;
  for (Event event; (*source)->next(event).code() != Status::Code::kEndOfStream;) {
    if (const auto* imu = std::get_if<ImuSample>(&event)) {
      ++imus;
      last_imu = imu->stamp;
    }
    if (std::holds_alternative<Scan>(event)) ++scans;
    if (std::holds_alternative<ReferencePose>(event)) ++poses;
  }
  EXPECT_EQ(imus, imu_written);
  EXPECT_NEAR(last_imu, 0.1 * static_cast<double>((imu_written - 1) / 10) + 0.01 * static_cast<double>((imu_written - 1) % 10),
              1e-12);
  const std::size_t rounds = imu_written / 10;  // the IMU error came in round `rounds`, before its scan
  EXPECT_EQ(scans, rounds - 1);
  EXPECT_EQ(pcd_files, scans);
  EXPECT_EQ(poses, rounds);
}

// `tether run` with a sink on a full disk (/dev/full): the other sink gets every frame, and the
// run ends with exit status 1 and the sink's file in the error.
TEST(FullDisk, ARunWithASinkOnAFullDiskFailsAndTheOtherSinkIsComplete) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this system";
  TempDir dir;
  dir.write("pipeline.yaml",
            "source: { module: sim, scenario: indoor_easy, duration: 1.0 }\n"
            "preprocess:\n  - { module: voxel_grid, leaf: 0.1 }\n"
            "registration: { module: vgicp, resolution: 0.25 }\n"
            "estimator: { mode: tight, window: 2.0 }\n"
            "init: { from_reference: true }\n"
            "sinks:\n  - { module: trajectory, name: full, path: /dev/full }\n  - { module: trajectory, path: ok.tum }\n");
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    ::dup2(fds[1], STDERR_FILENO);
    ::dup2(fds[1], STDOUT_FILENO);
    const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
    ::execl(tether.c_str(), "tether", "run", dir.file("pipeline.yaml").c_str(), "--out", dir.file("out").c_str(), "--no-progress",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[1]);
  std::string output;
  char buffer[4096];
  for (ssize_t n; (n = ::read(fds[0], buffer, sizeof(buffer))) > 0;) output.append(buffer, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << output;
  EXPECT_EQ(WEXITSTATUS(status), 1) << output;
  EXPECT_NE(output.find("the run's output is incomplete: sink 'full': /dev/full: write failed: No space left on device"),
            std::string::npos)
      << output;
  auto poses = read_tum(dir.file("out/ok.tum"));
  ASSERT_TRUE(poses) << poses.status().message();
  EXPECT_GE(poses->size(), 5u) << output;  // 1 s of 10 Hz scans, from the first
  EXPECT_TRUE(std::filesystem::exists(dir.file("out/summary.json")));
}

// A map too large for the memory the process may take (RLIMIT_AS): an error naming the file.
TEST(MemoryLimit, AMapTooLargeForMemoryIsAnError) {
#ifdef TETHER_TEST_ASAN
  GTEST_SKIP() << "the sanitizers reserve terabytes of address space: RLIMIT_AS does not apply";
#endif
  TempDir dir;
  const std::string path = dir.file("map.pcd");
  {
    // 4 million points of 3 values in 24 MB of text: 96 MB of values and 48 MB of points.
    std::ofstream out(path, std::ios::binary);
    const int n = 4000000;
    out << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << n << "\nHEIGHT 1\nPOINTS " << n
        << "\nDATA ascii\n";
    const std::string line = "1 2 3\n";
    std::string block;
    for (int i = 0; i < 10000; ++i) block += line;
    for (int i = 0; i < n / 10000; ++i) out << block;
  }
  const std::string message = in_child([&] {
    std::ifstream statm("/proc/self/statm");
    long pages = 0;
    statm >> pages;
    const rlim_t now = static_cast<rlim_t>(pages) * static_cast<rlim_t>(::sysconf(_SC_PAGESIZE));
    const rlimit limit{now + (48u << 20), now + (48u << 20)};  // the file fits, the values do not
    if (::setrlimit(RLIMIT_AS, &limit) != 0) return std::string("setrlimit failed");
    auto cloud = read_point_cloud(path);
    return cloud ? std::string("read") : cloud.status().message();
  });
  EXPECT_NE(message.find(path + ": not enough memory to read it"), std::string::npos) << message;
}

// `tether run` limited to 1 GiB of address space (ulimit -v), with a prior map of 1.2 GB (a
// sparse file: no disk space taken): exit status 1 and the map named, not std::bad_alloc's abort.
TEST(MemoryLimit, ARunWhoseMapDoesNotFitInMemoryIsAnError) {
#ifdef TETHER_TEST_ASAN
  GTEST_SKIP() << "the sanitizers reserve terabytes of address space: RLIMIT_AS does not apply";
#endif
  TempDir dir;
  {
    DatasetWriter writer;
    ASSERT_TRUE(writer.open(dir.file("data"), DatasetMetadata{}));
    for (int i = 0; i < 20; ++i) {
      ImuSample imu;
      imu.stamp = 0.01 * i;
      imu.acc = Vector3(0.0, 0.0, 9.81);
      ASSERT_TRUE(writer.write(imu));
    }
    auto cloud = std::make_shared<PointCloud>();
    cloud->stamp = 0.2;
    for (int i = 0; i < 100; ++i) cloud->points.emplace_back(1.0f + 0.1f * i, 2.0f, 0.5f);
    Scan scan;
    scan.cloud = cloud;
    ASSERT_TRUE(writer.write(Event(scan)));
    ReferencePose pose;
    pose.stamp = 0.2;
    ASSERT_TRUE(writer.write(pose));
    ASSERT_TRUE(writer.close());
  }
  const std::string map = dir.file("big.pcd");
  {
    const long long n = 100000000;  // 1.2 GB of x y z floats, all zero
    const std::string header = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + std::to_string(n) +
                               "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) + "\nDATA binary\n";
    std::ofstream(map, std::ios::binary) << header;
    std::filesystem::resize_file(map, header.size() + 12 * n);
  }
  dir.write("pipeline.yaml",
            "source: { module: dataset, path: data }\nmap: { path: big.pcd }\n"
            "registration: { module: vgicp }\nestimator: { mode: tight }\ninit: { from_reference: true }\n"
            "sinks:\n  - { module: trajectory, path: out.tum }\n");
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    ::dup2(fds[1], STDERR_FILENO);
    ::dup2(fds[1], STDOUT_FILENO);
    const rlimit limit{1u << 30, 1u << 30};  // tether itself takes under 400 MB of address space
    if (::setrlimit(RLIMIT_AS, &limit) != 0) ::_exit(126);
    const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
    ::execl(tether.c_str(), "tether", "run", dir.file("pipeline.yaml").c_str(), "--out", dir.file("out").c_str(), "--no-progress",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[1]);
  std::string output;
  char buffer[4096];
  for (ssize_t n; (n = ::read(fds[0], buffer, sizeof(buffer))) > 0;) output.append(buffer, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << "signal " << WTERMSIG(status) << "\n" << output;
  EXPECT_EQ(WEXITSTATUS(status), 1) << output;
  EXPECT_NE(output.find(map + ": not enough memory to read it (1200000137 bytes)"), std::string::npos) << output;
}

}  // namespace
}  // namespace tether
