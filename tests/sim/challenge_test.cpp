// A blackout that darkens the IMU too (a kidnapping): the sim source emits no scan, no reference
// pose and no IMU sample inside it, and everything before and after; the route carries the sensor
// on meanwhile, and the interval is labelled.
#include "test_util.hpp"

#include <tether/engine/host.hpp>
#include <tether/params.hpp>
#include <tether/source.hpp>

#include <fstream>

namespace tether::sim {
namespace {

namespace fs = std::filesystem;

const char* kKidnap = R"(name: kidnap
seed: 5
world: indoor
sensor: { type: kinect, columns: 32, rows: 28 }
map: { spacing: 0.5 }
trajectory:
  start: [3, 6.2, 0]
  idle_start: 0.5
  waypoints:
    - { xy: [3, 6.2], wait: 1.5 }
    - { xy: [7, 6.2], speed: 5.0, accel: 9.0 }
challenges:
  - { type: blackout, start: 2.0, end: 3.5, imu: false, label: kidnap }
)";

struct Stream {
  std::shared_ptr<Source> source;  ///< outlives the events (their clouds come from the module)
  std::vector<Event> events;
  std::string intervals;  ///< intervals.csv as written
};

Stream run(const std::string& text, const std::string& name) {
  const fs::path dir = testing::fresh_dir(name);
  std::ofstream(dir / "scenario.yaml") << text;
  ModuleHost host;
  auto info = host.find(ModuleKind::kSource, "sim");
  EXPECT_TRUE(info.is_ok()) << info.status().to_string();
  auto source = host.create<Source>("sim");
  EXPECT_TRUE(source.is_ok());
  if (!info || !source) return {};
  Config params =
      Config::parse("scenario: '" + (dir / "scenario.yaml").string() + "'\ncache_dir: '" + (dir / "cache").string() + "'\n");
  ModuleContext context;
  context.num_threads = 2;
  const Status status = (*source)->configure(with_defaults(params, info->params), context);
  EXPECT_TRUE(status.is_ok()) << status.to_string();
  if (!status) return {};
  Stream out;
  out.source = *source;
  Event e;
  while (out.source->next(e).is_ok()) out.events.push_back(e);
  std::ifstream in(dir / "cache" / "intervals.csv");
  out.intervals.assign(std::istreambuf_iterator<char>(in), {});
  return out;
}

TEST(SimKidnap, NothingIsEmittedWhileTheRigIsDark) {
  const Stream s = run(kKidnap, "kidnap");
  ASSERT_FALSE(s.events.empty());
  std::size_t scans_before = 0, scans_after = 0, imu_before = 0, imu_after = 0;
  Vector3 last_before = Vector3::Zero(), first_after = Vector3::Zero();
  bool seen_after = false;
  for (const Event& e : s.events) {
    const double t = stamp_of(e);
    EXPECT_FALSE(t >= 2.0 && t < 3.5) << "event " << e.index() << " at " << t << " s inside the dark interval";
    const bool before = t < 2.0;
    if (std::holds_alternative<Scan>(e)) ++(before ? scans_before : scans_after);
    if (std::holds_alternative<ImuSample>(e)) ++(before ? imu_before : imu_after);
    if (const auto* r = std::get_if<ReferencePose>(&e)) {
      if (before) last_before = r->T_world_imu.translation();
      if (!before && !seen_after) first_after = r->T_world_imu.translation();
      seen_after |= !before;
    }
  }
  // Kinect at 10 Hz, IMU at 200 Hz: everything up to the dark and from its end on.
  EXPECT_EQ(scans_before, 20u);
  EXPECT_GT(scans_after, 10u);
  EXPECT_EQ(imu_before, 400u);
  EXPECT_GT(imu_after, 200u);
  // Carried on meanwhile: it comes back elsewhere.
  EXPECT_GT((first_after - last_before).head<2>().norm(), 3.5);
  EXPECT_NE(s.intervals.find(",kidnap"), std::string::npos) << s.intervals;
}

TEST(SimKidnap, APlainBlackoutKeepsTheImuAndTheEmptyFrames) {
  std::string text = kKidnap;
  text.replace(text.find(", imu: false"), 12, "");
  const Stream s = run(text, "blackout");
  std::size_t imu_dark = 0, empty_dark = 0;
  for (const Event& e : s.events) {
    const double t = stamp_of(e);
    if (t < 2.0 || t >= 3.5) continue;
    if (std::holds_alternative<ImuSample>(e)) ++imu_dark;
    if (const auto* scan = std::get_if<Scan>(&e)) empty_dark += scan->cloud->empty() ? 1 : 0;
  }
  EXPECT_EQ(imu_dark, 300u);
  EXPECT_EQ(empty_dark, 15u);
}

TEST(SimKidnap, OnlyABlackoutDarkensTheImu) {
  std::string text = kKidnap;
  text.replace(text.find("type: blackout"), 14, "type: degeneration");
  try {
    parse_scenario(Config::parse(text, "kidnap.yaml"));
    ADD_FAILURE() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("challenges[0].imu"), std::string::npos) << e.what();
  }
}

TEST(SimKidnap, TheShippedScenarioJumpsTenMetres) {
  const std::string path = std::string(TETHER_SOURCE_DIR) + "/config/scenarios/indoor_kidnap.yaml";
  Scenario scenario = parse_scenario(Config::load_file(path));
  ASSERT_EQ(scenario.challenges.size(), 1u);
  const ChallengeSpec kidnap = scenario.challenges[0];
  EXPECT_EQ(kidnap.label, "kidnap");
  EXPECT_FALSE(kidnap.imu);
  scenario.sensor.columns = 8;  // the route only
  scenario.sensor.rows = 8;
  auto sim = Simulator::create(scenario, 1);
  ASSERT_TRUE(sim.is_ok()) << sim.status().to_string();
  const SplineTrajectory& traj = (*sim)->trajectory();
  const Vector3 dark = traj.pose(kidnap.start).translation(), back = traj.pose(kidnap.end).translation();
  EXPECT_GE((back - dark).head<2>().norm(), 10.0);
  // Calm at both ends of the dark: standing still when it starts and when it ends.
  EXPECT_LT(traj.kinematics(kidnap.start - 0.1).v_world.norm(), 0.1);
  EXPECT_LT(traj.kinematics(kidnap.end + 0.05).v_world.norm(), 0.1);
  EXPECT_GT((*sim)->duration() - kidnap.end, 35.0);
  EXPECT_GT(kidnap.start, 35.0);
}

}  // namespace
}  // namespace tether::sim
