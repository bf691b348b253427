#include <tether/engine/host.hpp>
#include <tether/testing/window_fixture.hpp>

#include <cmath>
#include <random>

namespace tether::testing {

PointCloud fixture_room(unsigned seed, std::size_t points) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud cloud;
  cloud.points.reserve(points);
  for (std::size_t i = 0; i < points; ++i) {
    const float a = u(rng), b = u(rng);
    switch (i % 8) {
      case 0: cloud.points.emplace_back(-3.0f, -2.5f + 5 * a, -1.0f + 3 * b); break;   // walls
      case 1: cloud.points.emplace_back(3.0f, -2.5f + 5 * a, -1.0f + 3 * b); break;
      case 2: cloud.points.emplace_back(-3.0f + 6 * a, -2.5f, -1.0f + 3 * b); break;
      case 3: cloud.points.emplace_back(-3.0f + 6 * a, 2.5f, -1.0f + 3 * b); break;
      case 4: cloud.points.emplace_back(-3.0f + 6 * a, -2.5f + 5 * b, -1.0f); break;   // floor
      case 5: cloud.points.emplace_back(-3.0f + 6 * a, -2.5f + 5 * b, 2.0f); break;    // ceiling
      case 6: cloud.points.emplace_back(1.0f + 0.6f * a, -1.5f, -1.0f + 1.2f * b); break;  // a box's faces
      default: cloud.points.emplace_back(-1.8f, 0.5f + 0.8f * a, -1.0f + 0.9f * b); break;
    }
  }
  // Off the voxel grid's boundaries: walls exactly on a voxel face are a pathological case.
  for (auto& p : cloud.points) p += Eigen::Vector3f(0.13f, 0.07f, 0.11f);
  return cloud;
}

WindowFixture::WindowFixture(const WindowFixtureOptions& options) : options_(options) {
  auto backend = ModuleHost().create_configured<RegistrationBackend>("vgicp", Config::parse("resolution: 0.5"));
  if (!backend) {
    status_ = backend.status();
    return;
  }
  backend_ = *backend;
  std::shared_ptr<const TargetModel> map;
  EstimatorSettings settings = options_.settings;
  if (options_.map) {
    auto built = backend_->build_target(fixture_room(1, 40000));
    if (!built) {
      status_ = built.status();
      return;
    }
    map = *built;
  } else {
    settings.mode = EstimatorMode::kOdometry;
  }
  estimator_ = std::make_unique<Estimator>(settings, *backend_, map);
  InitialState initial;
  initial.T_world_imu = options_.start;
  estimator_->set_initial_state(initial);
}

WindowFixture::~WindowFixture() = default;

void WindowFixture::add_plugin(std::shared_ptr<FactorPlugin> plugin, std::string name) {
  if (estimator_) estimator_->add_plugin(std::move(plugin), std::move(name));
}

void WindowFixture::add_measurement(const AuxMeasurement& measurement) {
  if (estimator_) estimator_->add_measurement(measurement);
}

Result<FrameOutput> WindowFixture::step() {
  if (!estimator_) return status_;
  const double t = stamp_ < 0.0 ? 0.0 : stamp_ + 1.0 / options_.rate;
  for (; imu_stamp_ <= t + 0.01 + 1e-9; imu_stamp_ += 0.005) {
    ImuSample s;
    s.stamp = imu_stamp_;
    s.acc = Vector3(0.0, 0.0, options_.settings.gravity);
    estimator_->add_imu(s);
  }
  PointCloud cloud = fixture_room(static_cast<unsigned>(index_) + 7, options_.points);
  cloud.stamp = t;
  stamp_ = t;
  return estimator_->add_frame(index_++, cloud);
}

std::vector<FrameOutput> WindowFixture::run(int frames) {
  std::vector<FrameOutput> out;
  last_error_ = Status::ok();
  for (int i = 0; i < frames; ++i) {
    Result<FrameOutput> r = step();
    if (!r) {
      last_error_ = r.status();
      break;
    }
    out.push_back(std::move(*r));
  }
  return out;
}

}  // namespace tether::testing
