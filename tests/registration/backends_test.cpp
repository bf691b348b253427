// The conformance suite instantiated for the in-tree backends.
#include "conformance/registration_conformance.hpp"

namespace tether::testing {

INSTANTIATE_TEST_SUITE_P(
    InTree, RegistrationConformance,
    // Share of starts within 1 m / 5 deg that must converge, per real pair. Single-level vgicp
    // (1 m voxels, one voxel per point) stops in a wrong minimum from 4-5 deg on KITTI (14-18 of
    // 20 here); its coarse levels are what widens the basin, and they are opt-in because the
    // estimator's per-frame alignments start from the IMU prediction and would pay for them.
    ::testing::Values(BackendUnderTest{"vgicp", "{resolution: 1.0, k_neighbors: 10}", "vgicp", 0.7},
                      BackendUnderTest{"vgicp", "{resolution: 1.0, coarse_levels: 2}", "vgicp_multires", 0.95},
                      BackendUnderTest{"ndt", "{resolution: 1.0}", "ndt", 0.95},
                      BackendUnderTest{"ndt", "{resolution: 1.0, coarse_levels: 2}", "ndt_multires", 0.95}),
    backend_test_name);

}  // namespace tether::testing
