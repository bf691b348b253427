// The registration factor against the real VGICP backend on the small_gicp pair.
#include <tether/engine/estimator/registration_factor.hpp>
#include <tether/factor/se3_manifold.hpp>
#include <tether/engine/host.hpp>
#include <tether/io.hpp>
#include <tether/lie.hpp>
#include <tether/preprocessor.hpp>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include "test_scenes.hpp"

namespace tether {
namespace {

struct Fixture {
  std::shared_ptr<RegistrationBackend> backend;
  std::shared_ptr<const TargetModel> target;
  std::shared_ptr<const SourceModel> source;
  std::shared_ptr<const SourceModel> sparse_source;  ///< every 23rd point: central differences rarely straddle a voxel boundary
};

template <typename T>
std::shared_ptr<T> make(const ModuleHost& host, const std::string& name, const std::string& yaml) {
  auto info = host.find(KindOf<T>::value, name);
  auto object = host.create<T>(name);
  if (!info || !object) return nullptr;
  if (!(*object)->configure(with_defaults(Config::parse(yaml), info->params), ModuleContext{})) return nullptr;
  return *object;
}

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture out;
    ModuleHost host;
    out.backend = make<RegistrationBackend>(host, "vgicp", "resolution: 1.0\n");
    auto grid = make<Preprocessor>(host, "voxel_grid", "leaf: 0.25\n");
    auto target = read_point_cloud(testing::test_data("small_gicp_pair/target.ply"));
    auto source = read_point_cloud(testing::test_data("small_gicp_pair/source.ply"));
    if (!out.backend || !grid || !target || !source) return out;
    grid->process(*target, {});
    out.target = *out.backend->build_target(*target);
    PointCloud sparse;
    for (std::size_t i = 0; i < source->size(); i += 23) sparse.points.push_back(source->points[i]);
    out.sparse_source = *out.backend->build_source(sparse);
    grid->process(*source, {});
    out.source = *out.backend->build_source(*source);
    return out;
  }();
  return f;
}

double half_cost(const ceres::CostFunction& cost, const std::vector<const double*>& params) {
  Eigen::Matrix<double, 7, 1> r;
  cost.Evaluate(params.data(), r.data(), nullptr);
  return 0.5 * r.squaredNorm();
}

// With relinearization on every call, 0.5 |r|^2 is the true 0.5 w c, so its numerical
// derivative along a tangent direction must match J^T r.
void check_gradient(bool unary) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.backend && f.target && f.source);
  RegistrationFactorSettings settings;
  settings.relinearize_rotation = 0.0;
  settings.relinearize_translation = 0.0;
  settings.weight = 0.7;
  RegistrationFactor factor(*f.backend, f.target, f.sparse_source, unary, settings);

  Isometry3 T_world_target = Isometry3::Identity(), T_world_source = Isometry3::Identity();
  T_world_target.linear() = Eigen::AngleAxisd(0.3, Vector3::UnitZ()).toRotationMatrix();
  T_world_target.translation() = Vector3(1.0, -2.0, 0.5);
  Isometry3 T_target_source = Isometry3::Identity();
  T_target_source.linear() = Eigen::AngleAxisd(0.02, Vector3(0.3, 0.2, 1.0).normalized()).toRotationMatrix();
  T_target_source.translation() = Vector3(0.45, 0.15, -0.02);
  T_world_source = (unary ? Isometry3::Identity() : T_world_target) * T_target_source;
  double pose_t[7], pose_s[7];
  pose_to_block(T_world_target, pose_t);
  pose_to_block(T_world_source, pose_s);
  std::vector<const double*> params = unary ? std::vector<const double*>{pose_s} : std::vector<const double*>{pose_t, pose_s};

  Eigen::Matrix<double, 7, 1> r;
  Eigen::Matrix<double, 7, 7, Eigen::RowMajor> J0, J1;
  double* jacobians[2] = {J0.data(), J1.data()};
  ASSERT_TRUE(factor.Evaluate(params.data(), r.data(), jacobians));
  const RegistrationLinearization lin = factor.last_linearization();
  ASSERT_GT(lin.terms.inliers, 100u);
  EXPECT_NEAR(0.5 * r.squaredNorm(), 0.5 * settings.weight * lin.terms.cost, 1e-6 * lin.terms.cost);

  Se3Manifold manifold;
  for (std::size_t block = 0; block < params.size(); ++block) {
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> J_tan;
    manifold.RightMultiplyByPlusJacobian(params[block], 7, (block == 0 ? J0 : J1).data(), J_tan.data());
    const Vector6 analytic = J_tan.transpose() * r;
    const double scale = analytic.cwiseAbs().maxCoeff();
    for (int k = 0; k < 6; ++k) {
      double best = std::numeric_limits<double>::infinity(), best_numeric = 0.0;
      for (const double h : {1e-4, 1e-5, 1e-6}) {
        Vector6 d = Vector6::Zero();
        d(k) = h;
        double plus[7], minus[7];
        manifold.Plus(params[block], d.data(), plus);
        manifold.Plus(params[block], Vector6(-d).data(), minus);
        std::vector<const double*> p_plus = params, p_minus = params;
        p_plus[block] = plus;
        p_minus[block] = minus;
        const double numeric = (half_cost(factor, p_plus) - half_cost(factor, p_minus)) / (2 * h);
        if (std::abs(numeric - analytic(k)) < best) {
          best = std::abs(numeric - analytic(k));
          best_numeric = numeric;
        }
      }
      EXPECT_LE(best, 1e-3 * scale + 1e-6) << "block " << block << " direction " << k << ": analytic " << analytic(k)
                                           << ", numeric " << best_numeric;
    }
  }
}

TEST(RegistrationFactor, UnaryGradientMatchesNumericalDerivativeOfTheCost) { check_gradient(true); }
TEST(RegistrationFactor, BinaryGradientMatchesForBothPoses) { check_gradient(false); }

TEST(RegistrationFactor, ReusesItsLinearizationForSmallMoves) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.backend && f.target && f.source);
  RegistrationFactor factor(*f.backend, f.target, f.source, true, RegistrationFactorSettings{});
  double pose[7];
  Isometry3 T = Isometry3::Identity();
  T.translation() = Vector3(0.45, 0.12, -0.02);
  pose_to_block(T, pose);
  const double* params[1] = {pose};
  Eigen::Matrix<double, 7, 1> r0, r1;
  factor.Evaluate(params, r0.data(), nullptr);
  T.translation().x() += 0.001;  // below the 5 mm threshold: the linear model
  pose_to_block(T, pose);
  factor.Evaluate(params, r1.data(), nullptr);
  EXPECT_EQ(factor.backend_evaluations(), 1u);
  EXPECT_GT((r1 - r0).norm(), 0.0);
  T.translation().x() += 0.05;  // beyond: the backend again
  pose_to_block(T, pose);
  factor.Evaluate(params, r1.data(), nullptr);
  EXPECT_EQ(factor.backend_evaluations(), 2u);
}

TEST(RegistrationFactor, LeavesOutDegenerateDirections) {
  RegistrationTerms terms;
  terms.inliers = 100;
  terms.num_points = 100;
  terms.cost = 10.0;
  terms.hessian = Matrix6::Identity() * 50.0;
  terms.hessian(3, 3) = 1e-12;  // nothing constrains x: a corridor
  terms.gradient = Vector6::Constant(1.0);
  const RegistrationLinearization lin = RegistrationFactor::linearize(Isometry3::Identity(), terms, RegistrationFactorSettings{});
  EXPECT_EQ(lin.rank, 5);
  const Matrix6 AtA = lin.A.transpose() * lin.A;
  EXPECT_NEAR(AtA(3, 3), 0.0, 1e-12);
  EXPECT_NEAR(AtA(0, 0), 25.0, 1e-9);
  EXPECT_NEAR(lin.b.squaredNorm() + lin.b_rest * lin.b_rest, terms.cost, 1e-9);
}

// Rotations weigh about range^2 more than translations; the scaled eigen-analysis must still
// reproduce the quadratic model exactly when every direction is kept.
TEST(RegistrationFactor, QuadraticModelIsExactUnderTheLengthScale) {
  Eigen::Matrix<double, 6, 6> M = Eigen::Matrix<double, 6, 6>::Random();
  RegistrationTerms terms;
  terms.inliers = terms.num_points = 1000;
  terms.hessian = M * M.transpose() + Matrix6::Identity();
  terms.hessian.topLeftCorner<3, 3>() *= 100.0;  // points ~10 m away
  terms.hessian.topRightCorner<3, 3>() *= 10.0;
  terms.hessian.bottomLeftCorner<3, 3>() *= 10.0;
  terms.gradient = Vector6::Random();
  terms.cost = 50.0;
  RegistrationFactorSettings settings;
  settings.weight = 0.7;
  const RegistrationLinearization lin = RegistrationFactor::linearize(Isometry3::Identity(), terms, settings);
  ASSERT_EQ(lin.rank, 6);
  EXPECT_NEAR(lin.length_scale, 10.0, 5.0);
  EXPECT_LT((lin.A.transpose() * lin.A - 0.5 * settings.weight * terms.hessian).norm(), 1e-9 * terms.hessian.norm());
  EXPECT_LT((lin.A.transpose() * lin.b - 0.5 * settings.weight * terms.gradient).norm(), 1e-9);
  EXPECT_NEAR(lin.b.squaredNorm() + lin.b_rest * lin.b_rest, settings.weight * terms.cost, 1e-9);
}

// A corridor (two walls, floor, ceiling) scanned twice: with GICP's plane covariances the only
// information along the axis is the regularization's in-plane pull, about eps of the normal one.
// The default floor leaves the axis to the IMU; a purely numerical floor would keep it.
TEST(RegistrationFactor, CorridorAxisIsLeftToTheImu) {
  ModuleHost host;
  auto backend = make<RegistrationBackend>(host, "vgicp", "resolution: 0.25\n");
  ASSERT_TRUE(backend);
  // Two scans of a 10 x 2 x 2.5 m corridor (tests/registration/conformance/test_scenes.hpp),
  // sampled independently: the same walls, different points.
  auto target_scan = backend->build_source(testing::make_corridor(10.0, 2.0, 2.5, 0.05, 0.002, 1));
  auto source_scan = backend->build_source(testing::make_corridor(10.0, 2.0, 2.5, 0.05, 0.002, 2));
  ASSERT_TRUE(target_scan && source_scan);
  auto target = backend->build_target(**target_scan);
  ASSERT_TRUE(target);
  Isometry3 T = Isometry3::Identity();
  T.translation().x() = 0.3;  // the true motion along the axis: nothing in the scans shows it
  RegistrationTerms terms;
  ASSERT_TRUE(backend->evaluate(**target, **source_scan, T, terms));
  ASSERT_GT(terms.inliers, 0u);

  const RegistrationLinearization lin = RegistrationFactor::linearize(T, terms, RegistrationFactorSettings{});
  EXPECT_EQ(lin.rank, 5);
  const Matrix6 AtA = lin.A.transpose() * lin.A;
  const Eigen::SelfAdjointEigenSolver<Matrix6> null(AtA);
  EXPECT_GT(std::abs(null.eigenvectors()(3, 0)), 0.99);  // what the factor leaves out is the axis
  EXPECT_LT(AtA(3, 3), 1e-6 * AtA.norm());
  EXPECT_GT(AtA(4, 4), 1e-3 * AtA.norm());  // across the corridor: kept

  RegistrationFactorSettings numerical;
  numerical.eigen_floor = 1e-9;
  const RegistrationLinearization kept = RegistrationFactor::linearize(T, terms, numerical);
  EXPECT_EQ(kept.rank, 6);
  const Matrix6 AtA_kept = kept.A.transpose() * kept.A;
  EXPECT_GT(AtA_kept(3, 3), 0.0);
  EXPECT_LT(AtA_kept(3, 3), 0.01 * AtA_kept(4, 4));  // weak, and only the regularization's
}

TEST(RegistrationFactor, NoOverlapContributesNothing) {
  RegistrationTerms terms;  // inliers == 0
  const RegistrationLinearization lin = RegistrationFactor::linearize(Isometry3::Identity(), terms, RegistrationFactorSettings{});
  EXPECT_EQ(lin.rank, 0);
  EXPECT_EQ(lin.A.norm(), 0.0);
  EXPECT_EQ(lin.b_rest, 0.0);
}

}  // namespace
}  // namespace tether
