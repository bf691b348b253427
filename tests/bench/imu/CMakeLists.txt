tether_add_benchmark(bench_imu SOURCES bench_imu.cpp)
if(TARGET bench_imu)
  target_include_directories(bench_imu PRIVATE "${PROJECT_SOURCE_DIR}/tests/estimator")
endif()
