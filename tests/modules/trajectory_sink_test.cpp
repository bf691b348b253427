// sink/trajectory: formats, and nothing lost when the process dies without finishing.
#include "module_fixture.hpp"

#include <tether/io.hpp>
#include <tether/sink.hpp>

#include <sys/wait.h>

#include <csignal>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace tether {
namespace {

using test::make_configured;
using test::TempDir;

FrameOutput frame(int i) {
  FrameOutput f;
  f.index = static_cast<std::uint64_t>(i);
  f.stamp = 100.0 + 0.1 * i;
  f.T_world_imu.translation() = Vector3(i, 2.0 * i, -0.5 * i);
  f.T_world_imu.linear() = Eigen::AngleAxisd(0.01 * i, Vector3::UnitZ()).toRotationMatrix();
  f.status = TrackingStatus::kTrackingOnMap;
  return f;
}

TEST(TrajectorySink, WritesTumThatReadsBack) {
  TempDir dir;
  auto sink = make_configured<Sink>("trajectory", "path: out.tum\n", dir.path());
  ASSERT_TRUE(sink) << sink.status().message();
  FrameOutput init = frame(0);
  init.status = TrackingStatus::kInitializing;
  ASSERT_TRUE((*sink)->write(init));  // skipped: no pose yet
  for (int i = 1; i <= 20; ++i) ASSERT_TRUE((*sink)->write(frame(i)));
  ASSERT_TRUE((*sink)->finish());
  auto poses = read_tum(dir.file("out.tum"));
  ASSERT_TRUE(poses) << poses.status().message();
  ASSERT_EQ(poses->size(), 20u);
  EXPECT_NEAR(poses->back().stamp, 102.0, 1e-9);
  EXPECT_TRUE(poses->back().T_world_imu.isApprox(frame(20).T_world_imu, 1e-7));
}

TEST(TrajectorySink, ANoScansReportIsNoPoseButAState) {
  TempDir dir;
  auto tum = make_configured<Sink>("trajectory", "path: out.tum\n", dir.path());
  auto states = make_configured<Sink>("trajectory", "path: states.csv\nformat: states\n", dir.path());
  ASSERT_TRUE(tum && states);
  FrameOutput silent = frame(2);
  silent.stamp = 103.5;  // the last frame's state, stamped when the silence was found
  silent.status = TrackingStatus::kNoScans;
  for (const FrameOutput& f : {frame(1), frame(2), silent, frame(3)}) {
    ASSERT_TRUE((*tum)->write(f));
    ASSERT_TRUE((*states)->write(f));
  }
  ASSERT_TRUE((*tum)->finish() && (*states)->finish());
  auto poses = read_tum(dir.file("out.tum"));
  ASSERT_TRUE(poses);
  EXPECT_EQ(poses->size(), 3u);
  std::ifstream in(dir.file("states.csv"));
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 5u);  // the header and 4 states
  EXPECT_EQ(lines[3].rfind("103.500000000,no_scans,", 0), 0u) << lines[3];
}

TEST(TrajectorySink, WritesKitti) {
  TempDir dir;
  auto sink = make_configured<Sink>("trajectory", "path: sub/out.txt\nformat: kitti\n", dir.path());
  ASSERT_TRUE(sink) << sink.status().message();
  for (int i = 1; i <= 5; ++i) ASSERT_TRUE((*sink)->write(frame(i)));
  ASSERT_TRUE((*sink)->finish());
  auto poses = read_kitti(dir.file("sub/out.txt"));
  ASSERT_TRUE(poses);
  ASSERT_EQ(poses->size(), 5u);
  EXPECT_TRUE(poses->at(2).T_world_imu.isApprox(frame(3).T_world_imu, 1e-7));
}

TEST(TrajectorySink, WritesStatesAsCsv) {
  TempDir dir;
  auto sink = make_configured<Sink>("trajectory", "path: states.csv\nformat: states\n", dir.path());
  ASSERT_TRUE(sink) << sink.status().message();
  FrameOutput f = frame(3);
  f.status = TrackingStatus::kLost;
  f.v_world = Vector3(0.7, -0.2, 0.01);
  f.acc_bias = Vector3(0.03, -0.04, 0.05);
  f.gyro_bias = Vector3(1.5e-3, -2e-3, 1e-3);
  f.covariance.diagonal() << 1e-6, 4e-6, 9e-6, 0.01, 0.04, 0.09;
  ASSERT_TRUE((*sink)->write(f));
  ASSERT_TRUE((*sink)->finish());
  std::ifstream in(dir.file("states.csv"));
  std::string header, line;
  ASSERT_TRUE(std::getline(in, header));
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(header.rfind("stamp,status,x,y,z,qx,qy,qz,qw,vx,vy,vz,acc_bias_x", 0), 0u) << header;
  std::vector<std::string> cells;
  std::stringstream row(line);
  for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
  ASSERT_EQ(cells.size(), 24u) << line;
  EXPECT_EQ(cells[1], "lost");
  EXPECT_NEAR(std::stod(cells[0]), 100.3, 1e-9);
  EXPECT_NEAR(std::stod(cells[2]), 3.0, 1e-6);
  EXPECT_NEAR(std::stod(cells[9]), 0.7, 1e-6);
  EXPECT_NEAR(std::stod(cells[13]), -0.04, 1e-9);
  EXPECT_NEAR(std::stod(cells[15]), 1.5e-3, 1e-12);
  EXPECT_NEAR(std::stod(cells[19]), 2e-3, 1e-9);  // sigma_ry
  EXPECT_NEAR(std::stod(cells[23]), 0.3, 1e-6);   // sigma_z
  const Eigen::Quaterniond q(std::stod(cells[8]), std::stod(cells[5]), std::stod(cells[6]), std::stod(cells[7]));
  EXPECT_TRUE(q.toRotationMatrix().isApprox(f.T_world_imu.linear(), 1e-8));
}

TEST(TrajectorySink, NothingWrittenIsLostWhenTheProcessIsKilled) {
  TempDir dir;
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto sink = make_configured<Sink>("trajectory", "path: killed.tum\n", dir.path());
    if (!sink) _exit(3);
    for (int i = 1; i <= 50; ++i) {
      if (!(*sink)->write(frame(i))) _exit(4);
    }
    std::raise(SIGKILL);  // no finish(), no destructors, no stdio flush
    _exit(5);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
  auto poses = read_tum(dir.file("killed.tum"));
  ASSERT_TRUE(poses) << poses.status().message();
  EXPECT_EQ(poses->size(), 50u);
}

TEST(TrajectorySink, UnwritablePathIsAClearError) {
  auto sink = make_configured<Sink>("trajectory", "path: /proc/no_such_dir/out.tum\n");
  ASSERT_FALSE(sink);
  EXPECT_NE(sink.status().message().find("/proc/no_such_dir/out.tum: cannot open for writing"), std::string::npos)
      << sink.status().message();
}

}  // namespace
}  // namespace tether
