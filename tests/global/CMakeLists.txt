# The global localizers (bbs2d, bbs4d, fpfh_ransac, scan_context) on simulated data, their bad-input behaviour
# and map cache, the conformance suite every global localizer passes, and a global localizer
# module built apart from the tree, loaded through the host.
set(global_modules tether_global_bbs2d tether_global_bbs4d tether_global_fpfh_ransac tether_global_scan_context)

tether_add_test(global_accuracy_test
  SOURCES accuracy_test.cpp
  LIBRARIES tether_sim_internal
  LABELS integration
  TIMEOUT 1800)  # bbs4d indoors takes ~50 s in Release; several times that under the sanitizers
target_include_directories(global_accuracy_test PRIVATE "${PROJECT_SOURCE_DIR}/tests/modules")
add_dependencies(global_accuracy_test ${global_modules})

# The out-of-tree example (external_module/, built on its own with find_package(tether)) compiled
# here into a folder of its own, off the normal module search path.
set(external_global_dir "${CMAKE_CURRENT_BINARY_DIR}/external_modules")
add_library(test_global_map_centroid MODULE external_module/map_centroid.cpp)
tether_target_options(test_global_map_centroid)
target_link_libraries(test_global_map_centroid PRIVATE tether::sdk)
set_target_properties(test_global_map_centroid PROPERTIES PREFIX "lib" OUTPUT_NAME "tether_global_map_centroid"
  LIBRARY_OUTPUT_DIRECTORY "${external_global_dir}" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

tether_add_test(global_host_test SOURCES host_test.cpp LABELS unit)
target_include_directories(global_host_test PRIVATE "${PROJECT_SOURCE_DIR}/tests/modules")
target_compile_definitions(global_host_test PRIVATE TETHER_EXTERNAL_GLOBAL_DIR="${external_global_dir}")
add_dependencies(global_host_test ${global_modules} test_global_map_centroid)

# ~2 min in all; fpfh_ransac's cache test builds the map's descriptors twice (~8 s each).
tether_add_test(global_conformance_test
  SOURCES conformance_test.cpp
  LIBRARIES tether_sim_internal
  LABELS integration)
target_include_directories(global_conformance_test PRIVATE "${PROJECT_SOURCE_DIR}/tests/modules")
target_compile_definitions(global_conformance_test PRIVATE TETHER_EXTERNAL_GLOBAL_DIR="${external_global_dir}")
add_dependencies(global_conformance_test ${global_modules} test_global_map_centroid)

tether_add_test(global_bad_input_test
  SOURCES bad_input_test.cpp
  LIBRARIES tether_sim_internal
  LABELS integration)
target_include_directories(global_bad_input_test PRIVATE "${PROJECT_SOURCE_DIR}/tests/modules")
add_dependencies(global_bad_input_test ${global_modules})

tether_add_test(global_cache_test
  SOURCES cache_test.cpp
  LIBRARIES tether_sim_internal
  LABELS unit)
target_include_directories(global_cache_test PRIVATE "${PROJECT_SOURCE_DIR}/tests/modules")
add_dependencies(global_cache_test ${global_modules})
if(TETHER_SANITIZE OR TETHER_TSAN)
  target_compile_definitions(global_accuracy_test PRIVATE TETHER_GLOBAL_QUICK)
endif()
