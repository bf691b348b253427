# tether::testing: what a factor-plugin or backend author tests with, installed with the SDK.
#   FakeWindow (fake_window.hpp)          a window of given frames that keeps the residuals added
#   check_jacobians (jacobian_check.hpp)  a cost function's Jacobians against central differences
#                                         on the pose manifold
#   WindowFixture (window_fixture.hpp)    a few simulated frames through the estimator with plugins
# The registration conformance suite is installed as sources next to it (share/tether/testing).
add_library(tether_testing SHARED src/jacobian_check.cpp src/window_fixture.cpp)
add_library(tether::testing ALIAS tether_testing)
tether_target_options(tether_testing)
set_target_properties(tether_testing PROPERTIES OUTPUT_NAME tether_testing EXPORT_NAME testing
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(tether_testing PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(tether_testing PUBLIC tether::core)

install(TARGETS tether_testing EXPORT tetherTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/tether DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")

tether_add_test(testing_test
  SOURCES testing_test.cpp
  LIBRARIES tether::testing
  LABELS unit)
add_dependencies(testing_test tether_registration_vgicp)
