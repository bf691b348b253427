// The conformance suite instantiated for the in-tree backends.
#include "conformance/registration_conformance.hpp"

namespace tether::testing {

INSTANTIATE_TEST_SUITE_P(InTree, RegistrationConformance,
                         // Share of starts within 1 m / 5 deg that must converge, per real pair. vgicp's defaults run
                         // two coarse levels first; with them turned off (1 m voxels, one voxel per point) it stops in
                         // a wrong minimum from 4-5 deg on KITTI (14-18 of 20 here), which is what a caller that
                         // starts from a prediction (the estimator, with AlignSettings::coarse_to_fine off) accepts.
                         ::testing::Values(BackendUnderTest{"vgicp", "{resolution: 1.0, k_neighbors: 10}", "vgicp", 0.95},
                                           BackendUnderTest{"vgicp", "{resolution: 1.0, coarse_levels: 0}", "vgicp_single_level",
                                                            0.7},
                                           BackendUnderTest{"ndt", "{resolution: 1.0}", "ndt", 0.95},
                                           BackendUnderTest{"ndt", "{resolution: 1.0, coarse_levels: 2}", "ndt_multires", 0.95}),
                         backend_test_name);

}  // namespace tether::testing
