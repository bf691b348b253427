// Dead reckoning with tether's IMU preintegration on a simulated scenario's perfect IMU (no noise,
// no bias), from the true state, against the true trajectory: the integration's own error, which
// the estimator cannot tell from motion where registration does not see (a corridor's axis).
// An evidence tool (not run by CTest).
//
//   build/bin/imu_drift_report SCENARIO.yaml [BEGIN END STEP HORIZON]
#include "scenario.hpp"
#include "simulator.hpp"

#include <tether/config.hpp>
#include <tether/estimator/imu_preintegration.hpp>
#include <tether/lie.hpp>

#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv) {
  using namespace tether;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SCENARIO.yaml [BEGIN END STEP HORIZON]\n", argv[0]);
    return 2;
  }
  const double begin = argc > 2 ? std::atof(argv[2]) : 10.0;
  const double end = argc > 3 ? std::atof(argv[3]) : 100.0;
  const double step = argc > 4 ? std::atof(argv[4]) : 10.0;
  const double horizon = argc > 5 ? std::atof(argv[5]) : 5.0;
  sim::Scenario scenario = sim::parse_scenario(Config::load_file(argv[1]));
  scenario.imu_noise = false;
  auto created = sim::Simulator::create(scenario, 1);
  if (!created) {
    std::fprintf(stderr, "%s\n", created.status().to_string().c_str());
    return 1;
  }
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
    std::printf("%7.1f %8.1f | %+8.4f %+8.4f %+8.4f | %8.3f     | %+.5f %+.5f %+.5f\n", t0, horizon, dp.x(), dp.y(), dp.z(), dr.norm(),
                acc.x(), acc.y(), acc.z());
  }
  return 0;
}
