# The VGICP source model's stages (kd-tree, k-NN, covariances) on a real scan; no PCL needed.
tether_add_benchmark(bench_covariances
  SOURCES bench_covariances.cpp ../../registration/conformance/test_scenes.cpp)
if(TARGET bench_covariances)
  target_include_directories(bench_covariances PRIVATE "${PROJECT_SOURCE_DIR}/modules/registration/vgicp/src"
    "${PROJECT_SOURCE_DIR}/modules/registration/common")
  target_link_libraries(bench_covariances PRIVATE OpenMP::OpenMP_CXX)
endif()

# tether's registration modules against PCL 1.13 GICP and NDT (PCL is compiled here only).
find_package(PCL 1.13 QUIET COMPONENTS common kdtree search registration)
if(NOT PCL_FOUND)
  message(STATUS "registration_bench: PCL not found, skipped")
  return()
endif()
tether_add_benchmark(registration_bench
  SOURCES registration_bench.cpp ../../registration/conformance/test_scenes.cpp
  LIBRARIES ${PCL_LIBRARIES})
if(TARGET registration_bench)
  target_include_directories(registration_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(registration_bench PRIVATE ${PCL_DEFINITIONS})
  # GCC 12 reports false array-bounds/uninitialized warnings inside PCL's Eigen code.
  target_compile_options(registration_bench PRIVATE -Wno-array-bounds -Wno-maybe-uninitialized -Wno-stringop-overflow)
  add_dependencies(registration_bench tether_registration_vgicp tether_registration_ndt)
endif()
