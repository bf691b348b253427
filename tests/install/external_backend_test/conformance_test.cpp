// The installed conformance suite instantiated out of tree, as a backend's own test does it.
#include <registration_conformance.hpp>

namespace tether::testing {

INSTANTIATE_TEST_SUITE_P(Installed, RegistrationConformance,
                         ::testing::Values(BackendUnderTest{"ndt", "{resolution: 1.0}", "ndt", 0.95}), backend_test_name);

}  // namespace tether::testing
