// Recorded motion: a trajectory from a TUM file (placed by offset and yaw) and IMU samples replayed
// from a recorded file, on the recording's clock; the parser names the key and the file's line for
// a missing file or a bad line; the shipped real-motion scenario on the shared real data (skipped
// when that data is absent).
#include "common/test_data.hpp"
#include "test_util.hpp"

#include <tether/engine/host.hpp>
#include <tether/io.hpp>
#include <tether/lie.hpp>
#include <tether/params.hpp>
#include <tether/source.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace tether::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kT0 = 1647090478.4;  // a Unix stamp, as real recordings have

// A smooth walk at 10 Hz: a loop with a rising heading, some roll and pitch and a bob.
Isometry3 synthetic_pose(double t) {
  Isometry3 T = Isometry3::Identity();
  T.translation() = Vector3(2.0 * std::sin(0.3 * t), 1.5 * std::cos(0.2 * t) - 1.5, 0.05 * std::sin(2.0 * t));
  T.linear() = (Eigen::AngleAxisd(0.4 * t, Vector3::UnitZ()) * Eigen::AngleAxisd(0.1 * std::sin(t), Vector3::UnitY()) *
                Eigen::AngleAxisd(0.08 * std::cos(1.3 * t), Vector3::UnitX()))
                   .toRotationMatrix();
  return T;
}

void write_tum(const fs::path& path, int count) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  std::fprintf(f, "# stamp x y z qx qy qz qw\n");
  for (int i = 0; i < count; ++i) {
    const double t = 0.1 * i;
    const Isometry3 T = synthetic_pose(t);
    const Eigen::Quaterniond q(T.linear());
    std::fprintf(f, "%.6f %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n", kT0 + t, T.translation().x(), T.translation().y(),
                 T.translation().z(), q.x(), q.y(), q.z(), q.w());
  }
  std::fclose(f);
}

// 100 Hz of made-up samples that start a little after the trajectory, as real ones do.
void write_imu(const fs::path& path, int count) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  for (int i = 0; i < count; ++i) {
    std::fprintf(f, "%.9f %.6f %.6f %.6f %.6f %.6f %.6f\n", kT0 + 0.31 + 0.01 * i, 0.01 * i, -9.8, 0.5, 0.001 * i, 0.02, -0.03);
  }
  std::fclose(f);
}

std::string scenario_text(const std::string& extra = "") {
  return R"(name: recorded
seed: 3
start_stamp: 100.0
world: indoor
sensor: { type: kinect, columns: 16, rows: 14 }
map: { spacing: 0.5 }
trajectory: { file: traj.tum, offset: [10, 5, 1.2], yaw_deg: 30, start: 2.0, duration: 8.0 }
)" + extra;
}

fs::path write_case(const std::string& name, const std::string& text) {
  const fs::path dir = testing::fresh_dir(name);
  write_tum(dir / "traj.tum", 150);
  write_imu(dir / "imu.txt", 1400);
  std::ofstream(dir / "scenario.yaml") << text;
  return dir;
}

Isometry3 placement() {
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(30.0 * M_PI / 180.0, Vector3::UnitZ()).toRotationMatrix();
  T.translation() = Vector3(10, 5, 1.2);
  return T;
}

// Largest position [m] and rotation [deg] difference between the simulator's pose and the
// placed file pose at every file stamp in [t_begin, t_end] (scenario time); returns how many.
std::size_t compare_to_file(const Simulator& sim, const std::vector<ReferencePose>& file, const Isometry3& T_world_file,
                            double t_zero, double t_begin, double t_end, double& max_m, double& max_deg) {
  max_m = max_deg = 0.0;
  std::size_t count = 0;
  for (const ReferencePose& p : file) {
    const double t = p.stamp - t_zero;
    if (t < t_begin || t > t_end) continue;
    ++count;
    const Isometry3 expected = T_world_file * p.T_world_imu;
    const Isometry3 got = sim.trajectory().pose(t);
    max_m = std::max(max_m, (got.translation() - expected.translation()).norm());
    max_deg = std::max(max_deg, so3_log(Eigen::Quaterniond(expected.linear().transpose() * got.linear())).norm() * 180.0 / M_PI);
  }
  std::printf("compared %zu poses: %.2g m, %.2g deg at most\n", count, max_m, max_deg);
  return count;
}

TEST(SimRecorded, TheTrajectoryPassesThroughTheFilePoses) {
  const fs::path dir = write_case("recorded_traj", scenario_text());
  const Scenario scenario = parse_scenario(Config::load_file((dir / "scenario.yaml").string()));
  auto sim = Simulator::create(scenario, 1);
  ASSERT_TRUE(sim.is_ok()) << sim.status().to_string();
  EXPECT_NEAR((*sim)->duration(), 8.0, 1e-9);
  auto file = read_tum((dir / "traj.tum").string());
  ASSERT_TRUE(file.is_ok());
  double max_m = 0.0, max_deg = 0.0;
  // The whole file, the parts outside the scenario's window included.
  EXPECT_EQ(compare_to_file(**sim, file.value(), placement(), kT0 + 2.0, -2.0, 12.9, max_m, max_deg), 150u);
  EXPECT_LT(max_m, 1e-3);
  EXPECT_LT(max_deg, 0.05);
  // The reference poses are the file's too, at the scan stamps (10 Hz here as there).
  const ReferencePose r = (*sim)->reference(5);
  EXPECT_NEAR(r.stamp, 100.5, 1e-9);
  EXPECT_LT((r.T_world_imu.translation() - (placement() * synthetic_pose(2.5)).translation()).norm(), 1e-3);
  // A simulated IMU along it agrees with the curve's motion: at rest it would read gravity, here
  // it reads the spline's specific force, which must be smooth and bounded for a walk.
  ImuGenerator generator(scenario, (*sim)->trajectory());
  double max_acc = 0.0;
  for (std::size_t j = 0; j < (*sim)->num_imu(); ++j) max_acc = std::max(max_acc, (*sim)->imu_sample(j, generator).acc.norm());
  EXPECT_LT(max_acc, 12.0);
}

TEST(SimRecorded, TheImuReplaysTheFileOnTheTrajectorysClock) {
  const fs::path dir = write_case("recorded_imu", scenario_text("imu: { file: imu.txt }\n"));
  Config params =
      Config::parse("scenario: '" + (dir / "scenario.yaml").string() + "'\ncache_dir: '" + (dir / "cache").string() + "'\n");
  ModuleHost host;
  auto info = host.find(ModuleKind::kSource, "sim");
  ASSERT_TRUE(info.is_ok()) << info.status().to_string();
  auto source = host.create<Source>("sim");
  ASSERT_TRUE(source.is_ok());
  ModuleContext context;
  context.num_threads = 1;
  ASSERT_TRUE((*source)->configure(with_defaults(params, info->params), context).is_ok());
  std::vector<ImuSample> replayed;
  Event e;
  while ((*source)->next(e).is_ok())
    if (const auto* s = std::get_if<ImuSample>(&e)) replayed.push_back(*s);
  auto file = read_imu_csv((dir / "imu.txt").string());
  ASSERT_TRUE(file.is_ok());
  // Scenario time 0 is the file's first pose + 2 s; the data runs 8 s, and the IMU to the end of
  // the last frame (8.0 s inclusive).
  std::vector<ImuSample> expected;
  for (const ImuSample& s : file.value()) {
    const double t = s.stamp - (kT0 + 2.0);
    if (t >= -1e-6 && t <= 8.0 + 1e-6) expected.push_back(s);
  }
  ASSERT_EQ(replayed.size(), expected.size());
  ASSERT_GT(replayed.size(), 790u);
  for (std::size_t i = 0; i < replayed.size(); ++i) {
    EXPECT_NEAR(replayed[i].stamp, 100.0 + expected[i].stamp - (kT0 + 2.0), 1e-6) << i;
    EXPECT_EQ(replayed[i].acc, expected[i].acc) << i;
    EXPECT_EQ(replayed[i].gyro, expected[i].gyro) << i;
  }
}

TEST(SimRecorded, LevellingTakesGravityFromTheRecordedImu) {
  // A rig standing level, recorded in a frame tilted by 5 deg: the file's poses are all R_tilt,
  // and the accelerometer reads gravity's reaction along its own z.
  const fs::path dir = testing::fresh_dir("recorded_level");
  const Eigen::Quaterniond q_tilt(Eigen::AngleAxisd(5.0 * M_PI / 180.0, Vector3(1.0, 2.0, 0.0).normalized()));
  {
    std::ofstream tum(dir / "tilted.tum");
    tum.precision(12);
    for (int i = 0; i < 50; ++i) {
      tum << kT0 + 0.1 * i << " 1 2 0.5 " << q_tilt.x() << " " << q_tilt.y() << " " << q_tilt.z() << " " << q_tilt.w() << "\n";
    }
    std::ofstream imu(dir / "imu.txt");
    imu.precision(12);
    for (int i = 0; i < 490; ++i) imu << kT0 + 0.01 * i << " 0 0 9.81 0 0 0\n";
  }
  const std::string text =
      "name: level\nworld: indoor\nsensor: kinect\nimu: { file: imu.txt }\n"
      "trajectory: { file: tilted.tum, offset: [5, 5, 1.2], level: LEVEL }\n";
  auto up_error_deg = [&](const std::string& level) {
    std::string yaml = text;
    yaml.replace(yaml.find("LEVEL"), 5, level);
    std::ofstream(dir / "scenario.yaml") << yaml;
    auto sim = Simulator::create(parse_scenario(Config::load_file((dir / "scenario.yaml").string())), 1);
    EXPECT_TRUE(sim.is_ok()) << sim.status().to_string();
    if (!sim) return 180.0;
    const Vector3 up = (*sim)->trajectory().pose(2.0).linear() * Vector3::UnitZ();
    return std::acos(std::clamp(up.z(), -1.0, 1.0)) * 180.0 / M_PI;
  };
  EXPECT_NEAR(up_error_deg("false"), 5.0, 1e-6);
  EXPECT_LT(up_error_deg("true"), 1e-6);
}

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  return text;
}

std::string parse_error(const std::string& name, const std::string& text, void (*spoil)(const fs::path&) = nullptr) {
  const fs::path dir = write_case(name, text);
  if (spoil != nullptr) spoil(dir);
  try {
    parse_scenario(Config::load_file((dir / "scenario.yaml").string()));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(SimRecorded, ErrorsNameTheKeyAndTheFileLine) {
  std::string error = parse_error("recorded_missing", scenario_text("imu: { file: nothere.csv }\n"));
  EXPECT_NE(error.find("scenario.yaml:8: imu.file"), std::string::npos) << error;
  EXPECT_NE(error.find("no such file"), std::string::npos) << error;
  EXPECT_NE(error.find("nothere.csv"), std::string::npos) << error;

  error = parse_error("recorded_bad_tum", scenario_text(), [](const fs::path& dir) {
    std::ofstream(dir / "traj.tum", std::ios::app) << "1647090493.4 1 2 3 0 0 0\n";
  });
  EXPECT_NE(error.find("scenario.yaml:7: trajectory.file"), std::string::npos) << error;
  EXPECT_NE(error.find("traj.tum:152: expected 8 numbers"), std::string::npos) << error;

  error = parse_error("recorded_bad_imu", scenario_text("imu: { file: imu.txt }\n"),
                      [](const fs::path& dir) { std::ofstream(dir / "imu.txt", std::ios::app) << "1647090500.0 0 0 x 0 0 0\n"; });
  EXPECT_NE(error.find("scenario.yaml:8: imu.file"), std::string::npos) << error;
  EXPECT_NE(error.find("imu.txt:1401"), std::string::npos) << error;

  error = parse_error("recorded_mixed", replace_all(scenario_text(), "duration: 8.0 }", "duration: 8.0, speed: 1 }"));
  EXPECT_NE(error.find("trajectory.speed"), std::string::npos) << error;
  error = parse_error("recorded_long", replace_all(scenario_text(), "duration: 8.0", "duration: 80.0"));
  EXPECT_NE(error.find("trajectory.duration"), std::string::npos) << error;
  error = parse_error("recorded_imu_alone", "name: x\nworld: indoor\nsensor: kinect\nduration: 5\nimu: { file: imu.txt }\n");
  EXPECT_NE(error.find("imu.file"), std::string::npos) << error;
  EXPECT_NE(error.find("needs the trajectory"), std::string::npos) << error;
}

// The shipped scenario on the real recording: its data live outside the repository (evaluation
// only), in the shared data folder.
TEST(SimRecorded, TheRealMotionScenarioReplaysTheRecording) {
  TETHER_SKIP_WITHOUT_SHARED_DATA("imu/real_imu_with_trajectory/traj.txt", "imu/real_imu_with_trajectory/imu.txt");
  const std::string data = tether::testing::shared_data("imu/real_imu_with_trajectory/");
  Config node = Config::load_file(std::string(TETHER_SOURCE_DIR) + "/config/scenarios/indoor_real_motion.yaml");
  node.set("trajectory.file", "'" + data + "traj.txt'", "<test>");
  node.set("imu.file", "'" + data + "imu.txt'", "<test>");
  node.set("sensor", "{ type: kinect, columns: 8, rows: 8 }", "<test>");
  Scenario scenario = parse_scenario(node);
  const RecordedTrajectory r = scenario.trajectory.recorded;
  auto sim = Simulator::create(scenario, 1);
  ASSERT_TRUE(sim.is_ok()) << sim.status().to_string();
  Isometry3 T_world_file = Isometry3::Identity();
  T_world_file.linear() = Eigen::AngleAxisd(r.yaw, Vector3::UnitZ()).toRotationMatrix();
  T_world_file.translation() = r.offset;
  double max_m = 0.0, max_deg = 0.0;
  EXPECT_EQ(
      compare_to_file(**sim, r.poses, T_world_file, r.poses.front().stamp + r.start, 0.0, (*sim)->duration(), max_m, max_deg),
      801u);
  EXPECT_LT(max_m, 1e-3);
  EXPECT_LT(max_deg, 0.05);
  // Every recorded sample of the window, none made up.
  const double t_zero = r.poses.front().stamp + r.start;
  std::size_t in_window = 0;
  for (const ImuSample& s : scenario.imu.recorded) {
    const double t = s.stamp - t_zero;
    in_window += t >= -1e-6 && t <= (*sim)->duration() + 1e-6 ? 1 : 0;
  }
  EXPECT_EQ((*sim)->num_imu(), in_window);
  EXPECT_NEAR(static_cast<double>(in_window), 100.0 * (*sim)->duration(), 2.0);
  // The recording's gravity is the trajectory's -z: mean specific force along the walk, rotated
  // by the poses, within a degree of up (which is why the scenario does not level it).
  ImuGenerator unused(scenario, (*sim)->trajectory());
  Vector3 mean = Vector3::Zero();
  for (std::size_t j = 0; j < (*sim)->num_imu(); ++j) {
    const ImuSample s = (*sim)->imu_sample(j, unused);
    mean += (*sim)->trajectory().pose(static_cast<double>((*sim)->imu_offset_ns(j)) * 1e-9).linear() * s.acc;
  }
  mean /= static_cast<double>((*sim)->num_imu());
  EXPECT_LT(std::acos(mean.normalized().z()) * 180.0 / M_PI, 1.0);
  EXPECT_NEAR(mean.norm(), 9.81, 0.05);
}

}  // namespace
}  // namespace tether::sim
