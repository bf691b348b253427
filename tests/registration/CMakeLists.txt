# The registration conformance suite (one parametrized GoogleTest suite, reusable by backends
# built elsewhere: compile conformance/*.cpp into your test and instantiate it) and its
# instantiation for the in-tree backends.
set(conformance_sources conformance/registration_conformance.cpp conformance/test_scenes.cpp)

tether_add_test(registration_conformance_test
  SOURCES backends_test.cpp ${conformance_sources}
  LABELS unit data
  TIMEOUT 900)
add_dependencies(registration_conformance_test tether_registration_vgicp tether_registration_ndt)
if(TETHER_SANITIZE OR TETHER_TSAN)
  target_compile_definitions(registration_conformance_test PRIVATE TETHER_REGISTRATION_QUICK)
endif()

tether_add_test(registration_map_cache_test
  SOURCES map_cache_test.cpp conformance/test_scenes.cpp
  LABELS unit)
add_dependencies(registration_map_cache_test tether_registration_vgicp tether_registration_ndt)

# The modules' private building blocks (k-NN, covariances, voxel hash, NDT score).
tether_add_test(registration_internals_test
  SOURCES internals_test.cpp
  LIBRARIES OpenMP::OpenMP_CXX
  LABELS unit)
target_include_directories(registration_internals_test PRIVATE "${PROJECT_SOURCE_DIR}/modules/registration/vgicp/src"
  "${PROJECT_SOURCE_DIR}/modules/registration/common")

# Installed for backends built elsewhere: tether_add_registration_conformance() (TetherTesting.cmake).
set(testing_share "${CMAKE_INSTALL_DATADIR}/tether/testing")
install(FILES conformance/registration_conformance.hpp conformance/registration_conformance.cpp
  conformance/test_scenes.hpp conformance/test_scenes.cpp
  DESTINATION "${testing_share}/registration/conformance")
install(FILES "${PROJECT_SOURCE_DIR}/tests/common/test_data.hpp" DESTINATION "${testing_share}/common")
install(DIRECTORY "${PROJECT_SOURCE_DIR}/tests/data/small_gicp_pair" DESTINATION "${testing_share}/data")
install(FILES "${PROJECT_SOURCE_DIR}/tools/cmake/TetherTesting.cmake" DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tether)
