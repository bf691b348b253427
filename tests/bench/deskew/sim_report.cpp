// Raw vs deskewed distances to the true surfaces over every frame of outdoor_01's shaking and
// quick-motion intervals (the test samples a few of them).
//
//   build/bin/deskew_sim_report [scenario.yaml]
#include <cstdio>

#include "sim_distortion.hpp"

int main(int argc, char** argv) {
  using namespace tether;
  const std::string file = argc > 1 ? argv[1] : TETHER_SOURCE_DIR "/config/scenarios/outdoor_01.yaml";
  test::SimDistortion sim(file, 200.0);
  if (!sim.status()) {
    std::fprintf(stderr, "%s\n", sim.status().to_string().c_str());
    return 1;
  }
  auto deskew = test::make_deskew("reference: start");
  auto gyro = test::make_deskew("reference: start");
  if (!deskew || !gyro) return 1;
  struct Interval {
    const char* label;
    double begin, end;
  };
  std::printf(
      "| interval | frames | points | raw [m] | IMU full state [m] | gyro only [m] | true trajectory [m] "
      "|\n|---|---|---|---|---|---|---|\n");
  for (const Interval& i :
       {Interval{"C_shaking", 185.0, 193.0}, Interval{"A_quick_motion", 62.0, 92.0}, Interval{"still (idle start)", 0.5, 4.5}}) {
    const test::DistortionFigures f = sim.measure(i.begin, i.end, 1, *deskew, *gyro);
    std::printf("| %s | %zu | %zu | %.4f | %.4f | %.4f | %.4f |\n", i.label, f.frames, f.points, f.raw, f.imu, f.gyro, f.truth);
  }
  return 0;
}
