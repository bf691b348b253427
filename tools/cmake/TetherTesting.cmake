# tether_add_registration_conformance(<target>)
# Compiles the registration conformance suite (installed with tether in share/tether/testing)
# into the GoogleTest executable <target>, which instantiates it for its backend in one of its
# own sources:
#
#   #include <registration_conformance.hpp>
#   namespace tether::testing {
#   INSTANTIATE_TEST_SUITE_P(Mine, RegistrationConformance,
#       ::testing::Values(BackendUnderTest{"my_backend", "{resolution: 1.0}"}), backend_test_name);
#   }
#
# The suite's small real pair comes with it; the KITTI pairs are read from
# TETHER_SHARED_DATA_DIR (a cache variable here, or the environment at run time) and their tests
# skip, saying so, without it. Run the test with TETHER_MODULE_PATH holding the backend's folder.
# TETHER_TESTING_DIR: set by tetherConfig.cmake (the installed share/tether/testing).
set(TETHER_SHARED_DATA_DIR "" CACHE PATH "Folder with tether's shared real sensor data (KITTI pairs); empty: those tests skip")

function(tether_add_registration_conformance target)
  find_package(GTest REQUIRED)
  set(dir "${TETHER_TESTING_DIR}/registration/conformance")
  target_sources(${target} PRIVATE "${dir}/registration_conformance.cpp" "${dir}/test_scenes.cpp")
  target_include_directories(${target} PRIVATE "${TETHER_TESTING_DIR}" "${dir}")
  target_compile_definitions(${target} PRIVATE
    TETHER_TEST_DATA_DIR="${TETHER_TESTING_DIR}/data"
    TETHER_SHARED_DATA_DIR="${TETHER_SHARED_DATA_DIR}")
  target_link_libraries(${target} PRIVATE tether::core GTest::gtest GTest::gtest_main)
endfunction()
