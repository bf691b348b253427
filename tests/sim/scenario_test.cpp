// Bad scenario files fail at configure() with the file, line and key path of the problem.
#include "test_util.hpp"

#include <tether/engine/host.hpp>
#include <tether/params.hpp>
#include <tether/source.hpp>

#include <fstream>

namespace tether::sim {
namespace {

const char* kGood = R"(name: good
seed: 1
world: indoor
sensor: kinect
map: { spacing: 0.5 }
trajectory:
  start: [3, 6.2, 0]
  waypoints:
    - [6, 6.2]
    - { xy: [6, 7], speed: 0.5 }
challenges:
  - { type: blackout, start: 1, end: 2 }
)";

// Configures the sim module with a scenario file holding `text`; returns the error message ("" if ok).
std::string configure_error(const std::string& text, const std::string& file_name = "bad.yaml") {
  const std::filesystem::path dir = testing::fresh_dir("scenario_" + file_name);
  const std::filesystem::path path = dir / file_name;
  std::ofstream(path) << text;
  ModuleHost host;
  auto info = host.find(ModuleKind::kSource, "sim");
  EXPECT_TRUE(info.is_ok()) << info.status().to_string();
  if (!info) return "no module";
  auto source = host.create<Source>("sim");
  EXPECT_TRUE(source.is_ok());
  if (!source) return "no module";
  Config params = Config::parse("scenario: '" + path.string() + "'\ncache_dir: '" + (dir / "cache").string() + "'\n");
  params = with_defaults(params, info->params);
  ModuleContext context;
  context.num_threads = 1;
  const Status status = (*source)->configure(params, context);
  return status.is_ok() ? "" : status.message();
}

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(SimScenario, AGoodFileConfigures) { EXPECT_EQ(configure_error(kGood, "good.yaml"), ""); }

TEST(SimScenario, BadFilesNameTheFileLineAndKeyPath) {
  struct Case {
    std::string text, expect_location, expect_reason;
  };
  const std::vector<Case> cases = {
      {replace(kGood, "seed: 1", "sede: 1"), "bad.yaml:2: sede", "did you mean 'seed'"},
      {replace(kGood, "sensor: kinect", "sensor: kinnect"), "bad.yaml:4: sensor", "did you mean 'kinect'"},
      {replace(kGood, "world: indoor", "world: moon"), "bad.yaml:3: world", "unknown world 'moon'"},
      {replace(kGood, "world: indoor\n", ""), "world", "missing required key"},
      {replace(kGood, "    - [6, 6.2]", "    - [6, abc]"), "bad.yaml:9: trajectory.waypoints[0][1]", "expected numbers"},
      {replace(kGood, "    - [6, 6.2]", "    - [6, 6.2, 1]"), "bad.yaml:9: trajectory.waypoints[0]", "expected 2 numbers"},
      {replace(kGood, "speed: 0.5", "speed: -1"), "bad.yaml:10: trajectory.waypoints[1].speed", "must be in"},
      {replace(kGood, "speed: 0.5", "sped: 0.5"), "bad.yaml:10: trajectory.waypoints[1].sped", "did you mean 'speed'"},
      {replace(kGood, "type: blackout", "type: blakout"), "bad.yaml:12: challenges[0].type", "did you mean 'blackout'"},
      {replace(kGood, "start: 1, end: 2", "start: 3, end: 2"), "bad.yaml:12: challenges[0].end", "must be greater than start"},
      {replace(kGood, "sensor: kinect", "sensor: { type: kinect, max_range: abc }"), "bad.yaml:4: sensor.max_range",
       "expected a number"},
      {replace(kGood, "sensor: kinect", "sensor: kinect\nimu: { rate: 0 }"), "bad.yaml:5: imu.rate", "must be in"},
      {replace(kGood, "map: { spacing: 0.5 }", "map: { keep: { min: [0, 0], max: [-1, 5] } }"), "bad.yaml:5: map.keep.max",
       "greater than min"},
      {"name: [unclosed\n", "bad.yaml:", "malformed YAML"},
  };
  for (const Case& c : cases) {
    const std::string error = configure_error(c.text);
    EXPECT_NE(error.find(c.expect_location), std::string::npos)
        << "got: " << error << "\nexpected location: " << c.expect_location;
    EXPECT_NE(error.find(c.expect_reason), std::string::npos) << "got: " << error << "\nexpected reason: " << c.expect_reason;
  }
}

TEST(SimScenario, ShippedScenariosParse) {
  for (const char* name : {"indoor_easy", "indoor_hard", "indoor_kidnap", "outdoor_01", "outdoor_02"}) {
    const std::string path = std::string(TETHER_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml";
    Scenario s;
    ASSERT_NO_THROW(s = parse_scenario(Config::load_file(path))) << path;
    EXPECT_EQ(s.name, name);
    EXPECT_FALSE(s.T_imu_lidar.isApprox(Isometry3::Identity()));
    if (std::string(name) != "indoor_easy") {
      EXPECT_FALSE(s.challenges.empty());
    }
  }
}

}  // namespace
}  // namespace tether::sim
