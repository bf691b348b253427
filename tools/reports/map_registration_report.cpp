// Scan-to-map registration on a simulated scenario, frame by frame, from the true pose and from
// the true pose shifted: where the map alone pins the pose, how far a converged alignment lands
// from the truth, and how weak the weakest constrained direction is. An evidence tool for the
// estimator's accuracy.
//
//   tether-map-registration-report SCENARIO.yaml PIPELINE.yaml [--begin S] [--end S] [--stride N]
//                                  [--shift M] [--rotation] [--profile-x] [--spectrum]
//
// The scan goes through the pipeline's preprocess chain and registration backend, so the figures
// are those the estimator's scan-to-map factor sees. --rotation also prints each frame's
// world-frame rotation error of the alignment from the truth [mrad]; --profile-x the cost along
// world x through the true pose (+-0.32 m in 0.04 m steps); --spectrum the eigen spectrum the
// estimator's scan-to-map factor sees at the true pose (S H S, rotations in metres, ascending,
// relative to the largest, each direction's dominant world axis), with the directions the
// factor's eigen floor leaves out marked.
#include "report_util.hpp"
#include "scenario.hpp"
#include "simulator.hpp"

#include <tether/config.hpp>
#include <tether/engine/estimator/registration_factor.hpp>
#include <tether/lie.hpp>
#include <tether/preprocessor.hpp>
#include <tether/registration.hpp>

#include <CLI/CLI.hpp>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace {

// The scaled eigen spectrum of the scan-to-map factor at T, each direction named by its largest
// world-frame component (r: rotation about, t: translation along), '-' where the floor drops it.
void print_spectrum(double t, const tether::TargetModel& target, const tether::SourceModel& source,
                    const tether::RegistrationBackend& backend, const tether::Isometry3& T) {
  using namespace tether;
  RegistrationTerms terms;
  if (!backend.evaluate(target, source, T, terms)) return;
  const RegistrationFactorSettings settings;
  const RegistrationLinearization lin = RegistrationFactor::linearize(T, terms, settings);
  const double max = lin.eigenvalues(5);
  std::printf("%6.1f spectrum (floor %.0e, L %.2f m):", t, settings.eigen_floor, lin.length_scale);
  const Matrix3 R = T.linear();
  for (int k = 0; k < 6; ++k) {
    Vector6 v = lin.eigenvectors.col(k);
    Vector6 w;  // in world axes (tangent [omega; v] of the source frame)
    w.head<3>() = R * v.head<3>();
    w.tail<3>() = R * v.tail<3>();
    Eigen::Index i = 0;
    w.cwiseAbs().maxCoeff(&i);
    const char* names[] = {"rx", "ry", "rz", "tx", "ty", "tz"};
    const bool kept = max > 0.0 && lin.eigenvalues(k) >= settings.eigen_floor * max;
    std::printf(" %s%.2e %s(%.2f)", kept ? "" : "-", max > 0.0 ? lin.eigenvalues(k) / max : 0.0, names[i], w(i));
  }
  std::printf("\n");
}

int report(const std::string& scenario_path, const std::string& pipeline_path, double begin, double end, int stride, double shift,
           bool print_rotation, bool profile_x, bool spectrum) {
  using namespace tether;
  using reports::fail;
  const sim::Scenario scenario = sim::parse_scenario(Config::load_file(scenario_path));
  const Config pipeline = Config::load_file(pipeline_path);
  auto created = sim::Simulator::create(scenario, 2);
  if (!created) fail(created.status().to_string());
  const sim::Simulator& sim = **created;

  std::vector<std::shared_ptr<Preprocessor>> chain;
  for (std::size_t i = 0; i < pipeline["preprocess"].size(); ++i) {
    const Config stage = pipeline["preprocess"][i];
    const std::string name = stage.get<std::string>("module");
    if (name == "deskew") continue;  // the simulated depth camera has a global shutter
    chain.push_back(reports::configured_module<Preprocessor>(name, stage, 2));
  }
  const Config reg = pipeline["registration"];
  const std::shared_ptr<RegistrationBackend> backend =
      reports::configured_module<RegistrationBackend>(reg.get_or<std::string>("module", "vgicp"), reg, 2);
  auto target = backend->build_target(sim.make_map());
  if (!target) fail(target.status().to_string());

  std::printf("%6s %6s %6s | %-26s | %-26s | %-26s | %s\n", "t", "pts", "inl%", "from truth: dx dy dz [m]",
              "from +x shift: dx dy dz", "from +y shift: dx dy dz", "weakest eig (dir)");
  std::vector<double> err_truth, err_shift;
  for (std::size_t k = 0; k < sim.num_scans(); k += static_cast<std::size_t>(stride)) {
    const double t = static_cast<double>(sim.scan_offset_ns(k)) * 1e-9;
    if (t < begin) continue;
    if (t > end) break;
    PointCloud cloud;
    sim.make_scan(k, cloud);
    for (Eigen::Vector3f& p : cloud.points) p = (scenario.T_imu_lidar * p.cast<double>()).cast<float>();
    PreprocessContext context;
    bool ok = true;
    for (auto& p : chain) ok = ok && p->process(cloud, context);
    if (!ok || cloud.size() < 50) {
      std::printf("%6.1f %6zu   (too few points)\n", t, cloud.size());
      continue;
    }
    auto source = backend->build_source(cloud);
    if (!source) continue;
    const Isometry3 T_true = sim.reference(k).T_world_imu;
    AlignSettings settings;
    RegistrationTerms terms;  // at the alignment from the truth
    auto run = [&](const Vector3& offset) {
      Isometry3 T0 = T_true;
      T0.translation() += offset;
      auto r = backend->align(**target, **source, T0, settings);
      Vector3 d = Vector3::Zero();
      if (r) d = r->T_target_source.translation() - T_true.translation();
      if (r && offset.isZero() && print_rotation) {  // world-frame rotation error [mrad]
        const Vector3 w = 1e3 * so3_log(Matrix3(r->T_target_source.linear() * T_true.linear().transpose()));
        std::printf("%6.1f rotation error (world) %+.3f %+.3f %+.3f mrad\n", t, w.x(), w.y(), w.z());
      }
      if (r && offset.isZero()) terms = r->terms;
      return d;
    };
    if (profile_x) {  // the cost along world x through the true pose
      for (int i = -8; i <= 8; ++i) {
        Isometry3 T = T_true;
        T.translation().x() += 0.04 * i;
        RegistrationTerms e;
        if (!backend->evaluate(**target, **source, T, e)) continue;
        std::printf("%6.1f x%+.2f cost %.1f inliers %zu grad_x %.1f\n", t, 0.04 * i, e.cost, e.inliers,
                    (T.linear() * e.gradient.tail<3>()).x());
      }
    }
    if (spectrum) print_spectrum(t, **target, **source, *backend, T_true);
    const Vector3 d0 = run(Vector3::Zero());
    const Vector3 dx = run(Vector3(shift, 0.0, 0.0));
    const Vector3 dy = run(Vector3(0.0, shift, 0.0));
    err_truth.push_back(d0.norm());
    err_shift.push_back(std::max(dx.norm(), dy.norm()));
    // The weakest direction of the Hessian's translation block, in world axes.
    Matrix3 Ht = terms.hessian.bottomRightCorner<3, 3>();
    const Matrix3 R = T_true.linear();
    const Eigen::SelfAdjointEigenSolver<Matrix3> eig(R * Ht * R.transpose());
    const Vector3 v = eig.eigenvectors().col(0);
    std::printf(
        "%6.1f %6zu %5.1f%% | %+.3f %+.3f %+.3f          | %+.3f %+.3f %+.3f          | %+.3f %+.3f %+.3f          | %.3g/%.3g "
        "(%+.2f %+.2f %+.2f)\n",
        t, cloud.size(),
        100.0 * static_cast<double>(terms.inliers) / static_cast<double>(std::max<std::size_t>(1, terms.num_points)), d0.x(),
        d0.y(), d0.z(), dx.x(), dx.y(), dx.z(), dy.x(), dy.y(), dy.z(), eig.eigenvalues()(0), eig.eigenvalues()(2), v.x(), v.y(),
        v.z());
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  std::printf("\nmedian |error| from truth %.4f m, from a %.2f m shift %.4f m (worse of x, y), %zu frames\n", median(err_truth),
              shift, median(err_shift), err_truth.size());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using tether::reports::fail;
  CLI::App app{"Scan-to-map registration on a simulated scenario, from the true pose and from it shifted"};
  std::string scenario_path, pipeline_path;
  double begin = 0.0, end = 1e9, shift = 0.15;
  int stride = 10;
  bool print_rotation = false, profile_x = false, spectrum = false;
  app.add_option("scenario", scenario_path, "Scenario YAML (config/scenarios/...)")->required()->check(CLI::ExistingFile);
  app.add_option("pipeline", pipeline_path, "Pipeline YAML whose preprocess chain and registration are used")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--begin", begin, "[s] first frame time")->capture_default_str();
  app.add_option("--end", end, "[s] last frame time");
  app.add_option("--stride", stride, "every N-th frame")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--shift", shift, "[m] initial offset along world x and y")->capture_default_str();
  app.add_flag("--rotation", print_rotation, "print the world-frame rotation error of each alignment");
  app.add_flag("--profile-x", profile_x, "print the cost along world x through the true pose");
  app.add_flag("--spectrum", spectrum, "print the scan-to-map factor's eigen spectrum at the true pose");
  tether::reports::parse_arguments(app, argc, argv);

  try {
    return report(scenario_path, pipeline_path, begin, end, stride, shift, print_rotation, profile_x, spectrum);
  } catch (const tether::ConfigError& e) {  // a malformed file, a key of the wrong type
    fail(e.what(), 2);
  }
}
