// The conformance suite that every registration backend must pass (issue 4): real pairs from
// ../shared/data against their references, convergence from random initial errors, the
// gradient against a numerical one, a symmetric PSD Hessian, corridor degeneracy, bad input,
// incremental targets, serialization and threading.
//
// A backend built anywhere instantiates it by module name and YAML parameters:
//
//   #include "registration_conformance.hpp"
//   namespace tether::testing {
//   INSTANTIATE_TEST_SUITE_P(Mine, RegistrationConformance,
//       ::testing::Values(BackendUnderTest{"my_backend", "{resolution: 1.0}"}), backend_test_name);
//   }
//
// and compiles registration_conformance.cpp and test_scenes.cpp into its test executable (against
// an installed tether: tether_add_registration_conformance(<target>), TetherTesting.cmake; the
// module is found by the module host's default search path or $TETHER_MODULE_PATH; the data by
// TETHER_SHARED_DATA_DIR, at build time or in the environment).
#pragma once

#include <tether/registration.hpp>

#include <gtest/gtest.h>

#include <memory>
#include <ostream>
#include <string>

namespace tether::testing {

/// One backend configuration to run the suite on.
struct BackendUnderTest {
  std::string module;              ///< module name as given to the host, e.g. "vgicp"
  std::string params_yaml = "{}";  ///< the `registration:` section without `module:`
  std::string label;               ///< test name suffix; defaults to the module name
  double min_success_rate = 0.9;   ///< fraction of random initial errors that must converge
};

std::ostream& operator<<(std::ostream& out, const BackendUnderTest& backend);

/// Name generator for INSTANTIATE_TEST_SUITE_P.
std::string backend_test_name(const ::testing::TestParamInfo<BackendUnderTest>& info);

/// Loads and configures the backend through the module host with `num_threads`; fails the
/// current test (returning null) if that does not work.
std::shared_ptr<RegistrationBackend> make_backend(const BackendUnderTest& backend, int num_threads = 2);

class RegistrationConformance : public ::testing::TestWithParam<BackendUnderTest> {
 protected:
  void SetUp() override;
  std::shared_ptr<RegistrationBackend> backend_;
};

}  // namespace tether::testing
