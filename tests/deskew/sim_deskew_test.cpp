// preprocess/deskew on the simulator's outdoor_01: in its shaking and quick-motion intervals the
// deskewed points fall to the sensor-noise level of the true surfaces (sim_distortion.hpp).
#include <gtest/gtest.h>

#include <cstdio>

#include "sim_distortion.hpp"

namespace tether {
namespace {

struct Interval {
  const char* label;
  double begin, end;  ///< [s] since the scenario start (config/scenarios/outdoor_01.yaml)
  std::size_t stride;
};

TEST(DeskewSim, Outdoor01ShakingAndQuickMotion) {
  test::SimDistortion sim(TETHER_SOURCE_DIR "/config/scenarios/outdoor_01.yaml", 200.0);
  ASSERT_TRUE(sim.status().is_ok()) << sim.status().to_string();
  auto deskew = test::make_deskew("reference: start");
  auto gyro = test::make_deskew("reference: start");
  ASSERT_TRUE(deskew && gyro);
  for (const Interval& interval : {Interval{"C_shaking", 185.0, 193.0, 4}, Interval{"A_quick_motion", 62.0, 92.0, 10}}) {
    const test::DistortionFigures f = sim.measure(interval.begin, interval.end, interval.stride, *deskew, *gyro);
    std::printf(
        "outdoor_01 %s: %zu frames, %zu points: median distance to the true surfaces raw %.4f m, "
        "IMU-deskewed %.4f m, gyro-only %.4f m, true trajectory %.4f m\n",
        interval.label, f.frames, f.points, f.raw, f.imu, f.gyro, f.truth);
    ASSERT_GE(f.frames, 5u);
    // Deskewed with the IMU within a few millimetres of the noise floor, far below the raw smear.
    EXPECT_LT(f.imu, f.truth + 0.004) << interval.label;
    EXPECT_LT(f.imu, 0.3 * f.raw) << interval.label;
    EXPECT_LT(f.gyro, 0.5 * f.raw) << interval.label;
  }
}

}  // namespace
}  // namespace tether
