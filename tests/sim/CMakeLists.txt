tether_add_test(sim_test
  SOURCES imu_test.cpp raycast_test.cpp sensor_test.cpp scenario_test.cpp dataset_test.cpp map_world_test.cpp
    challenge_test.cpp recorded_test.cpp
  LIBRARIES tether_sim_internal
  LABELS unit data)
# The module and the CLI must exist when the tests that load them run.
add_dependencies(sim_test tether_source_sim tether_cli)
if(TARGET tether_source_dataset)
  add_dependencies(sim_test tether_source_dataset)
endif()
