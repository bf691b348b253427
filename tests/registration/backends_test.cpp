// The conformance suite instantiated for the in-tree backends.
#include "conformance/registration_conformance.hpp"

namespace tether::testing {

INSTANTIATE_TEST_SUITE_P(
    InTree, RegistrationConformance,
    ::testing::Values(BackendUnderTest{"vgicp", "{resolution: 1.0, k_neighbors: 10}", "vgicp", 0.5},
                      BackendUnderTest{"vgicp", "{resolution: 1.0, coarse_levels: 2}", "vgicp_multires", 0.5},
                      BackendUnderTest{"ndt", "{resolution: 1.0}", "ndt", 0.5},
                      BackendUnderTest{"ndt", "{resolution: 1.0, coarse_levels: 2}", "ndt_multires", 0.5}),
    backend_test_name);

}  // namespace tether::testing
