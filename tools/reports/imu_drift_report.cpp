// Dead reckoning with tether's IMU preintegration on a simulated scenario's perfect IMU (no noise,
// no bias), from the true state, against the true trajectory: the integration's own error, which
// the estimator cannot tell from motion where registration does not see (a corridor's axis).
// An evidence tool.
//
//   tether-imu-drift-report SCENARIO.yaml [--begin S] [--end S] [--step S] [--horizon S]
#include "report_util.hpp"
#include "scenario.hpp"
#include "simulator.hpp"

#include <tether/config.hpp>
#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/lie.hpp>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

namespace {

int report(const std::string& scenario_path, double begin, double end, double step, double horizon) {
  using namespace tether;
  using reports::fail;
  sim::Scenario scenario = sim::parse_scenario(Config::load_file(scenario_path));
  scenario.imu_noise = false;
  auto created = sim::Simulator::create(scenario, 1);
  if (!created) fail(created.status().to_string());
  const sim::Simulator& sim = **created;
  sim::ImuGenerator generator(sim.scenario(), sim.trajectory());
  std::vector<ImuSample> imu;
  for (std::size_t j = 0; j < sim.num_imu(); ++j) {
    const std::int64_t offset = sim.imu_offset_ns(j);
    imu.push_back(generator.next(static_cast<double>(offset) * 1e-9, sim.stamp(offset)));
  }
  std::printf("%7s %8s | %-28s | %-12s | %s\n", "t0 [s]", "horizon", "position error x y z [m]", "rotation [mrad]",
              "equivalent acceleration error [m/s^2]");
  for (double t0 = begin; t0 + horizon <= end && t0 + horizon <= sim.duration(); t0 += step) {
    const sim::Kinematics k0 = sim.trajectory().kinematics(t0), k1 = sim.trajectory().kinematics(t0 + horizon);
    ImuPreintegration pre;
    const double s0 = scenario.start_stamp + t0;
    if (!pre.integrate(imu, s0, s0 + horizon)) continue;
    NavState state;
    state.T_world_imu.linear() = k0.q_world_imu.toRotationMatrix();
    state.T_world_imu.translation() = k0.p_world;
    state.v_world = k0.v_world;
    const NavState predicted = pre.predict(state, ImuBias{});
    const Vector3 dp = predicted.T_world_imu.translation() - k1.p_world;
    const Vector3 dr = 1e3 * so3_log(Matrix3(predicted.T_world_imu.linear() * k1.q_world_imu.toRotationMatrix().transpose()));
    const Vector3 acc = 2.0 * dp / (horizon * horizon);
    std::printf("%7.1f %8.1f | %+8.4f %+8.4f %+8.4f | %8.3f     | %+.5f %+.5f %+.5f\n", t0, horizon, dp.x(), dp.y(), dp.z(),
                dr.norm(), acc.x(), acc.y(), acc.z());
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  using tether::reports::fail;
  CLI::App app{"IMU dead reckoning on a simulated scenario's perfect IMU, against the true trajectory"};
  std::string scenario_path;
  double begin = 10.0, end = 100.0, step = 10.0, horizon = 5.0;
  app.add_option("scenario", scenario_path, "Scenario YAML (config/scenarios/...)")->required()->check(CLI::ExistingFile);
  app.add_option("--begin", begin, "[s] first start time")->capture_default_str();
  app.add_option("--end", end, "[s] no horizon ends later")->capture_default_str();
  app.add_option("--step", step, "[s] between start times")->capture_default_str()->check(CLI::Range(0.01, 1e4));
  app.add_option("--horizon", horizon, "[s] integration time")->capture_default_str()->check(CLI::Range(0.01, 1e4));
  tether::reports::parse_arguments(app, argc, argv);
  try {
    return report(scenario_path, begin, end, step, horizon);
  } catch (const tether::ConfigError& e) {  // a malformed file, a key of the wrong type
    fail(e.what(), 2);
  }
}
