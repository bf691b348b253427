# IMU preintegration, IMU factors, the SE(3) manifold and the IMU motion prediction.
tether_add_test(estimator_imu_test
  SOURCES imu_preintegration_test.cpp imu_factor_test.cpp se3_manifold_test.cpp imu_motion_test.cpp
          imu_real_data_test.cpp
  LIBRARIES GTest::gmock Threads::Threads
  LABELS unit data)

# Gravity and IMU-state estimation: synthetic, and on the simulator with vgicp, crop and voxel_grid.
tether_add_test(estimator_gravity_init_test SOURCES gravity_init_test.cpp LIBRARIES tether_sim_internal LABELS unit)
add_dependencies(estimator_gravity_init_test tether_registration_vgicp tether_preprocess_crop tether_preprocess_voxel_grid)
