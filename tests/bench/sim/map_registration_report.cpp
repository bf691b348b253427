// Scan-to-map registration on a simulated scenario, frame by frame, from the true pose and from
// the true pose shifted: where the map alone pins the pose, how far a converged alignment lands
// from the truth, and how weak the weakest constrained direction is. An evidence tool for the
// estimator's accuracy (not run by CTest).
//
//   build/bin/map_registration_report SCENARIO.yaml PIPELINE.yaml [BEGIN END STRIDE SHIFT]
//
// The scan goes through the pipeline's preprocess chain and registration backend, so the figures
// are those the estimator's scan-to-map factor sees. With ROTATION set, each frame also prints the
// world-frame rotation error of the alignment from the truth [mrad]; with PROFILE_X, the cost
// along world x through the true pose (+-0.32 m in 0.04 m steps).
#include "module_fixture.hpp"
#include "scenario.hpp"
#include "simulator.hpp"

#include <tether/config.hpp>
#include <tether/lie.hpp>
#include <tether/params.hpp>
#include <tether/preprocessor.hpp>
#include <tether/registration.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  using namespace tether;
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s SCENARIO.yaml PIPELINE.yaml [BEGIN END STRIDE SHIFT]\n", argv[0]);
    return 2;
  }
  const double begin = argc > 3 ? std::atof(argv[3]) : 0.0;
  const double end = argc > 4 ? std::atof(argv[4]) : 1e9;
  const int stride = argc > 5 ? std::max(1, std::atoi(argv[5])) : 10;
  const double shift = argc > 6 ? std::atof(argv[6]) : 0.15;

  const sim::Scenario scenario = sim::parse_scenario(Config::load_file(argv[1]));
  auto created = sim::Simulator::create(scenario, 2);
  if (!created) {
    std::fprintf(stderr, "%s\n", created.status().to_string().c_str());
    return 1;
  }
  const sim::Simulator& sim = **created;
  const Config pipeline = Config::load_file(argv[2]);

  std::vector<std::shared_ptr<Preprocessor>> chain;
  for (std::size_t i = 0; i < pipeline["preprocess"].size(); ++i) {
    const Config stage = pipeline["preprocess"][i];
    const std::string name = stage.get<std::string>("module");
    if (name == "deskew") continue;  // the simulated depth camera has a global shutter
    auto p = test::make_configured<Preprocessor>(name, stage, "", 2);
    if (!p) {
      std::fprintf(stderr, "%s\n", p.status().to_string().c_str());
      return 1;
    }
    chain.push_back(*p);
  }
  const Config reg = pipeline["registration"];
  auto made = test::make_configured<RegistrationBackend>(reg.get<std::string>("module"), reg, "", 2);
  if (!made) {
    std::fprintf(stderr, "%s\n", made.status().to_string().c_str());
    return 1;
  }
  const std::shared_ptr<RegistrationBackend> backend = *made;
  auto target = backend->build_target(sim.make_map());
  if (!target) {
    std::fprintf(stderr, "%s\n", target.status().to_string().c_str());
    return 1;
  }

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
      if (r && offset.isZero() && std::getenv("ROTATION") != nullptr) {  // world-frame rotation error [mrad]
        const Vector3 w = 1e3 * so3_log(Matrix3(r->T_target_source.linear() * T_true.linear().transpose()));
        std::printf("%6.1f rotation error (world) %+.3f %+.3f %+.3f mrad\n", t, w.x(), w.y(), w.z());
      }
      if (r && offset.isZero()) terms = r->terms;
      return d;
    };
    if (std::getenv("PROFILE_X") != nullptr) {  // the cost along world x through the true pose
      for (int i = -8; i <= 8; ++i) {
        Isometry3 T = T_true;
        T.translation().x() += 0.04 * i;
        RegistrationTerms e;
        if (!backend->evaluate(**target, **source, T, e)) continue;
        std::printf("%6.1f x%+.2f cost %.1f inliers %zu grad_x %.1f\n", t, 0.04 * i, e.cost, e.inliers,
                    (T.linear() * e.gradient.tail<3>()).x());
      }
    }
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
    std::printf("%6.1f %6zu %5.1f%% | %+.3f %+.3f %+.3f          | %+.3f %+.3f %+.3f          | %+.3f %+.3f %+.3f          | %.3g/%.3g (%+.2f %+.2f %+.2f)\n",
                t, cloud.size(), 100.0 * static_cast<double>(terms.inliers) / static_cast<double>(std::max<std::size_t>(1, terms.num_points)),
                d0.x(), d0.y(), d0.z(), dx.x(), dx.y(), dx.z(), dy.x(), dy.y(), dy.z(), eig.eigenvalues()(0),
                eig.eigenvalues()(2), v.x(), v.y(), v.z());
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  std::printf("\nmedian |error| from truth %.4f m, from a %.2f m shift %.4f m (worse of x, y), %zu frames\n",
              median(err_truth), shift, median(err_shift), err_truth.size());
  return 0;
}
