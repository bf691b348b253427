// Preintegration on a real IMU (../shared/data/imu/real_imu_with_trajectory): imu.txt at 100 Hz,
// traj.txt a LiDAR-inertial trajectory at 10 Hz of the same (IMU) frame, a reference rather than
// ground truth. Biases are unknown: a constant bias is estimated by least squares over the first
// 20 s (test set-up), and the predictions are evaluated on the rest.
#include <tether/engine/estimator/imu_preintegration.hpp>
#include <tether/io.hpp>
#include <tether/lie.hpp>

#include <gtest/gtest.h>

#include "common/test_data.hpp"

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace tether {
namespace {

const std::string kDir = testing::shared_data("imu/real_imu_with_trajectory/");

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

class RealImu : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!testing::missing_shared_data({"imu/real_imu_with_trajectory/imu.txt", "imu/real_imu_with_trajectory/traj.txt"})
             .empty()) {
      return;  // SetUp skips every test
    }
    auto imu_result = read_imu_csv(kDir + "imu.txt");
    auto traj_result = read_tum(kDir + "traj.txt");
    ASSERT_TRUE(imu_result.is_ok()) << imu_result.status().to_string();
    ASSERT_TRUE(traj_result.is_ok()) << traj_result.status().to_string();
    imu_ = new std::vector<ImuSample>(std::move(imu_result.value()));
    // Keep reference poses inside the IMU's time span (with a neighbour on each side for velocity).
    traj_ = new std::vector<ReferencePose>();
    for (const ReferencePose& p : traj_result.value()) {
      if (p.stamp >= imu_->front().stamp && p.stamp <= imu_->back().stamp) traj_->push_back(p);
    }
  }
  void SetUp() override {
    TETHER_SKIP_WITHOUT_SHARED_DATA("imu/real_imu_with_trajectory/imu.txt", "imu/real_imu_with_trajectory/traj.txt");
  }
  static void TearDownTestSuite() {
    delete imu_;
    delete traj_;
    imu_ = nullptr;
    traj_ = nullptr;
  }

  // State at reference pose k: its pose and the central-difference velocity.
  static NavState reference_state(std::size_t k) {
    const auto& t = *traj_;
    NavState s;
    s.T_world_imu = t[k].T_world_imu;
    s.v_world = (t[k + 1].T_world_imu.translation() - t[k - 1].T_world_imu.translation()) / (t[k + 1].stamp - t[k - 1].stamp);
    return s;
  }

  static ImuPreintegration preintegrate(double t_i, double t_j, const ImuBias& bias,
                                        const ImuPreintegrationSettings& settings = {}) {
    ImuPreintegration pre(settings, bias);
    EXPECT_TRUE(pre.integrate(*imu_, t_i, t_j).is_ok());
    return pre;
  }

  static std::vector<ImuSample>* imu_;
  static std::vector<ReferencePose>* traj_;
};

std::vector<ImuSample>* RealImu::imu_ = nullptr;
std::vector<ReferencePose>* RealImu::traj_ = nullptr;

// The IMU frame is the trajectory's frame: gravity, rotated into the world by the reference
// poses, points along +z (specific force), and the gyro integrates to the reference rotations.
TEST_F(RealImu, ImuFrameIsTheTrajectoryFrame) {
  ASSERT_GT(traj_->size(), 2000u);
  Vector3 mean_world_specific_force = Vector3::Zero();
  std::vector<double> gyro_error, reference_rotation;
  for (std::size_t k = 1; k + 1 < traj_->size(); ++k) {
    const ReferencePose& p = (*traj_)[k];
    const auto it =
        std::lower_bound(imu_->begin(), imu_->end(), p.stamp, [](const ImuSample& s, double t) { return s.stamp < t; });
    if (it == imu_->end()) continue;
    mean_world_specific_force += p.T_world_imu.linear() * it->acc;
    const ReferencePose& q = (*traj_)[k + 1];
    const ImuPreintegration pre = preintegrate(p.stamp, q.stamp, {});
    const Matrix3 dR_ref = p.T_world_imu.linear().transpose() * q.T_world_imu.linear();
    gyro_error.push_back(so3_log(Matrix3(pre.delta_R().transpose() * dR_ref)).norm());
    reference_rotation.push_back(so3_log(dR_ref).norm());
  }
  mean_world_specific_force /= static_cast<double>(traj_->size() - 2);
  const double tilt = std::acos(mean_world_specific_force.normalized().z());
  std::printf(
      "real IMU: mean specific force in the world %.3f %.3f %.3f m/s^2 (%.2f deg from +z); "
      "gyro vs reference over 0.1 s: median %.4f rad error for %.4f rad of rotation\n",
      mean_world_specific_force.x(), mean_world_specific_force.y(), mean_world_specific_force.z(), tilt * 180.0 / M_PI,
      median(gyro_error), median(reference_rotation));
  EXPECT_LT(tilt, 2.0 * M_PI / 180.0);
  EXPECT_NEAR(mean_world_specific_force.norm(), kStandardGravity, 0.3);
  EXPECT_LT(median(gyro_error), 0.25 * median(reference_rotation));
}

TEST_F(RealImu, PreintegrationPredictsTheReferencePose) {
  const auto& traj = *traj_;
  const double t0 = traj.front().stamp;

  // Test set-up: a constant bias by Gauss-Newton over 1 s windows in the first 20 s, on the
  // residual of Eq. (7) between reference states (weights: 0.01 rad, 0.05 m/s, 0.02 m).
  Vector9 weights;
  weights << Vector3::Constant(100.0), Vector3::Constant(20.0), Vector3::Constant(50.0);
  ImuBias bias;
  for (int iteration = 0; iteration < 4; ++iteration) {
    Matrix6 H = Matrix6::Zero();
    Vector6 b = Vector6::Zero();
    for (std::size_t k = 1; k + 11 < traj.size() && traj[k + 10].stamp < t0 + 20.0; k += 5) {
      const ImuPreintegration pre = preintegrate(traj[k].stamp, traj[k + 10].stamp, bias);
      ImuResidualJacobians J;
      const Vector9 r = weights.asDiagonal() * pre.residual(reference_state(k), bias, reference_state(k + 10), &J);
      const Eigen::Matrix<double, 9, 6> Jb = weights.asDiagonal() * J.d_bias_i;
      H += Jb.transpose() * Jb;
      b += Jb.transpose() * r;
    }
    bias = ImuBias::from_vector(bias.vector() - H.ldlt().solve(b));
  }
  std::printf("real IMU: estimated constant bias (first 20 s): acc %.4f %.4f %.4f m/s^2, gyro %.5f %.5f %.5f rad/s\n",
              bias.acc.x(), bias.acc.y(), bias.acc.z(), bias.gyro.x(), bias.gyro.y(), bias.gyro.z());
  EXPECT_LT(bias.acc.norm(), 0.5);
  EXPECT_LT(bias.gyro.norm(), 0.05);

  // Evaluation on the rest: from every other reference pose after 20 s, predict 0.1, 1 and 5 s ahead.
  struct Horizon {
    int steps;                          // reference poses ahead (10 Hz)
    double max_position, max_rotation;  // asserted bounds on the medians [m], [rad]
    std::vector<double> position, rotation;
  };
  // Bounds: several times the measured medians, and far below what a sign or frame error gives
  // (with gravity flipped the 1 s median is metres, see below).
  std::vector<Horizon> horizons = {{1, 0.002, 0.002, {}, {}}, {10, 0.06, 0.005, {}, {}}, {50, 1.5, 0.02, {}, {}}};
  std::vector<double> flipped_gravity_1s;
  ImuPreintegrationSettings flipped;
  flipped.gravity_world = -flipped.gravity_world;
  for (std::size_t k = 1; k + 51 < traj.size(); k += 2) {
    if (traj[k].stamp < t0 + 20.0) continue;
    const NavState x_i = reference_state(k);
    for (Horizon& h : horizons) {
      const ReferencePose& target = traj[k + h.steps];
      const NavState x_j = preintegrate(traj[k].stamp, target.stamp, bias).predict(x_i, bias);
      h.position.push_back((x_j.T_world_imu.translation() - target.T_world_imu.translation()).norm());
      h.rotation.push_back(so3_log(Matrix3(x_j.T_world_imu.linear().transpose() * target.T_world_imu.linear())).norm());
    }
    const NavState wrong = preintegrate(traj[k].stamp, traj[k + 10].stamp, bias, flipped).predict(x_i, bias);
    flipped_gravity_1s.push_back((wrong.T_world_imu.translation() - traj[k + 10].T_world_imu.translation()).norm());
  }
  for (const Horizon& h : horizons) {
    const double p = median(h.position), r = median(h.rotation);
    std::printf(
        "real IMU: prediction over %.1f s (%zu starts): median position error %.4f m, rotation error %.4f rad "
        "(%.3f deg)\n",
        0.1 * h.steps, h.position.size(), p, r, r * 180.0 / M_PI);
    EXPECT_LT(p, h.max_position) << 0.1 * h.steps << " s";
    EXPECT_LT(r, h.max_rotation) << 0.1 * h.steps << " s";
  }
  std::printf("real IMU: negative control, gravity flipped: median 1 s position error %.2f m\n", median(flipped_gravity_1s));
  EXPECT_GT(median(flipped_gravity_1s), 5.0);
}

}  // namespace
}  // namespace tether
