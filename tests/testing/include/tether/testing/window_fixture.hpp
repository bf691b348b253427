// A small sliding window on simulated frames, to see a factor plugin's effect on the estimate in a
// dozen lines:
//
//   tether::testing::WindowFixtureOptions options;
//   options.map = false;                                 // odometry: nothing but the plugin knows the yaw
//   options.start.linear() = Eigen::AngleAxisd(0.2, tether::Vector3::UnitZ()).toRotationMatrix();
//   tether::testing::WindowFixture fixture(options);
//   ASSERT_TRUE(fixture.status()) << fixture.status().message();
//   fixture.add_plugin(my_plugin, "heading_prior");
//   for (int i = 0; i < 20; ++i) fixture.add_measurement(heading_at(0.1 * i, 0.0));
//   const auto out = fixture.run(20);                    // 2 s at 10 Hz
//   EXPECT_NEAR(yaw(out.back().T_world_imu), 0.0, 0.01);
//
// The scene: a still sensor at the world origin (the truth is the identity for every frame) in a
// 6 x 5 x 3 m room with a few boxes, scanned with `points` points a frame; an IMU at 200 Hz that
// measures gravity only; the vgicp backend loaded through the module host (the in-tree or
// installed modules, or $TETHER_MODULE_PATH); the estimator in tight mode with the room as its
// map, or in odometry mode without it. The estimator starts at `start` with the settings' priors.
//
// Part of tether::testing (installed). Not thread-safe; one fixture per test.
#pragma once

#include <tether/engine/estimator/estimator.hpp>
#include <tether/factor_plugin.hpp>
#include <tether/registration.hpp>

#include <memory>
#include <string>
#include <vector>

namespace tether::testing {

struct WindowFixtureOptions {
  bool map = true;                            ///< the room as a prior map (tight mode); false: odometry
  double rate = 10.0;                         ///< [Hz] frames
  std::size_t points = 3000;                  ///< a frame's points
  Isometry3 start = Isometry3::Identity();    ///< the estimator's initial pose (the truth is the identity)
  EstimatorSettings settings = default_settings();

  static EstimatorSettings default_settings() {
    EstimatorSettings s;
    s.window = 1.0;
    return s;
  }
};

/// Points on the walls, floor and ceiling of the fixture's room and on its boxes, around the
/// origin; `seed` draws a different sample of the same surfaces.
PointCloud fixture_room(unsigned seed, std::size_t points);

class WindowFixture {
 public:
  explicit WindowFixture(const WindowFixtureOptions& options = WindowFixtureOptions{});
  ~WindowFixture();
  WindowFixture(const WindowFixture&) = delete;
  WindowFixture& operator=(const WindowFixture&) = delete;

  /// Not ok when the backend could not be loaded or the map built (then nothing else works).
  const Status& status() const { return status_; }

  void add_plugin(std::shared_ptr<FactorPlugin> plugin, std::string name);
  void add_measurement(const AuxMeasurement& measurement);

  /// The next frame (at stamp() + 1 / rate, after its IMU samples); its output or the estimator's error.
  Result<FrameOutput> step();
  /// `frames` steps; stops at the first error (the outputs so far are returned; see last_error()).
  std::vector<FrameOutput> run(int frames);
  const Status& last_error() const { return last_error_; }

  /// The stamp of the last frame [s] (negative before the first).
  double stamp() const { return stamp_; }
  Estimator& estimator() { return *estimator_; }

 private:
  WindowFixtureOptions options_;
  Status status_ = Status::ok();
  Status last_error_ = Status::ok();
  std::shared_ptr<RegistrationBackend> backend_;
  std::unique_ptr<Estimator> estimator_;
  double stamp_ = -1.0;
  double imu_stamp_ = 0.0;
  std::uint64_t index_ = 0;
};

}  // namespace tether::testing
