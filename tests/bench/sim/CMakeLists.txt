# Generation speed of the simulator per shipped scenario (measured, never asserted).
tether_add_benchmark(sim_bench SOURCES sim_bench.cpp LIBRARIES tether_sim_internal)

# Evidence tool (not run by CTest): scan-to-map registration from the true pose, frame by frame.
add_executable(map_registration_report map_registration_report.cpp)
tether_target_options(map_registration_report)
target_link_libraries(map_registration_report PRIVATE tether::core tether_sim_internal GTest::gtest)
target_include_directories(map_registration_report PRIVATE ${PROJECT_SOURCE_DIR}/tests/modules)
add_dependencies(map_registration_report tether_preprocess_crop tether_preprocess_voxel_grid tether_registration_vgicp
  tether_registration_ndt)

# Evidence tool (not run by CTest): IMU dead reckoning on the perfect simulated IMU.
add_executable(imu_drift_report imu_drift_report.cpp)
tether_target_options(imu_drift_report)
target_link_libraries(imu_drift_report PRIVATE tether::core tether_sim_internal)
