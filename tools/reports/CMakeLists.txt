# Report tools: evidence a user runs on a scenario or a recording (installed next to `tether`).
#   tether-map-registration-report  scan-to-map alignment from the true pose, frame by frame
#   tether-imu-drift-report         dead reckoning on the perfect simulated IMU
#   tether-ouster-deskew-report     raw against deskewed Ouster frames registered to their map
# The simulator reports link the simulator's library (its ground truth); the module host loads
# every module they use.
set(report_tools)
if(TARGET tether_sim_internal)
  add_executable(tether_map_registration_report map_registration_report.cpp)
  target_link_libraries(tether_map_registration_report PRIVATE tether_sim_internal)
  set_target_properties(tether_map_registration_report PROPERTIES OUTPUT_NAME tether-map-registration-report)
  add_dependencies(tether_map_registration_report tether_preprocess_crop tether_preprocess_voxel_grid
    tether_registration_vgicp tether_registration_ndt)

  add_executable(tether_imu_drift_report imu_drift_report.cpp)
  target_link_libraries(tether_imu_drift_report PRIVATE tether_sim_internal)
  set_target_properties(tether_imu_drift_report PROPERTIES OUTPUT_NAME tether-imu-drift-report)
  list(APPEND report_tools tether_map_registration_report tether_imu_drift_report)
endif()

add_executable(tether_ouster_deskew_report ouster_deskew_report.cpp)
set_target_properties(tether_ouster_deskew_report PROPERTIES OUTPUT_NAME tether-ouster-deskew-report)
add_dependencies(tether_ouster_deskew_report tether_preprocess_deskew tether_preprocess_crop tether_preprocess_voxel_grid
  tether_registration_vgicp)
list(APPEND report_tools tether_ouster_deskew_report)

foreach(tool IN LISTS report_tools)
  tether_target_options(${tool})
  target_link_libraries(${tool} PRIVATE tether::core CLI11::CLI11)
endforeach()
install(TARGETS ${report_tools} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
