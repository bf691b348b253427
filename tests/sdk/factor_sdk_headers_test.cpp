// The factor SDK's headers (factor_headers.cpp, generated) in a program that links
// tether::factor_sdk alone: the pose block layout and the SE(3) manifold without the engine.
#include <tether/factor/pose_block.hpp>
#include <tether/factor/se3_manifold.hpp>

#include <cmath>
#include <cstdio>

int main() {
  tether::Isometry3 T = tether::Isometry3::Identity();
  T.translation() = tether::Vector3(1.0, 2.0, 3.0);
  double x[tether::PoseBlock::kSize];
  tether::pose_to_block(T, x);
  const double delta[tether::PoseBlock::kTangentSize] = {0.0, 0.0, 0.0, 0.5, 0.0, 0.0};  // [omega; v]
  double moved[tether::PoseBlock::kSize];
  const tether::Se3Manifold manifold;
  const bool plus = manifold.Plus(x, delta, moved);
  const bool ok = plus && std::abs(tether::pose_from_block(moved).translation().x() - 1.5) < 1e-12 &&
                  tether::block_size(tether::StateBlock::kBias) == tether::BiasBlock::kSize &&
                  manifold.AmbientSize() == tether::PoseBlock::kSize;
  std::puts(ok ? "factor sdk headers: ok" : "factor sdk headers: the factor SDK misbehaves");
  return ok ? 0 : 1;
}
