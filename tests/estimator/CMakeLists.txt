# IMU preintegration, IMU factors, the SE(3) manifold and the IMU motion prediction.
tether_add_test(estimator_imu_test
  SOURCES imu_preintegration_test.cpp imu_factor_test.cpp se3_manifold_test.cpp imu_motion_test.cpp
          imu_real_data_test.cpp
  LIBRARIES GTest::gmock Threads::Threads)
