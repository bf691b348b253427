# A factor plugin of your own, built against an installed tether. Copy this folder, rename the
# plugin, and:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/usr/local && cmake --build build
#   TETHER_MODULE_PATH=$PWD/build tether modules --kind factor
# then list it in a pipeline's `factors:` (see the README's factor plugins section).
cmake_minimum_required(VERSION 3.25)
project(tether_factor_template LANGUAGES C CXX)
find_package(tether REQUIRED)

# A factor plugin links tether::factor_sdk (tether::sdk plus Ceres, tether/factor/pose_block.hpp
# and se3_manifold.hpp); tether_add_module does it for the kind `factor`.
tether_add_module(factor heading_prior SOURCES heading_prior.cpp)

# Its tests, on tether::testing (installed with tether, with GoogleTest): `ctest --test-dir build`.
find_package(GTest QUIET)
if(GTest_FOUND AND TARGET tether::testing)
  enable_testing()
  add_executable(heading_prior_test heading_prior_test.cpp)
  target_link_libraries(heading_prior_test PRIVATE tether::testing GTest::gtest GTest::gtest_main)
  add_dependencies(heading_prior_test tether_factor_heading_prior)
  add_test(NAME heading_prior_test COMMAND heading_prior_test)
  set_tests_properties(heading_prior_test PROPERTIES
    ENVIRONMENT "TETHER_MODULE_PATH=${CMAKE_CURRENT_BINARY_DIR}:${TETHER_INSTALLED_MODULE_DIR}")
endif()
