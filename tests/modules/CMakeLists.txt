tether_add_test(modules_test SOURCES dataset_source_test.cpp preprocess_test.cpp trajectory_sink_test.cpp jsonl_sink_test.cpp
                LIBRARIES nlohmann_json::nlohmann_json LABELS unit data)

# Resource limits (a folder that cannot be written, a file-size limit, an address-space limit)
# set in child processes: errors naming the path, never crashes.
tether_add_test(resource_limits_test SOURCES resource_limits_test.cpp LABELS unit)
add_dependencies(resource_limits_test tether_cli tether_source_sim tether_source_dataset tether_sink_trajectory tether_sink_jsonl
  tether_preprocess_voxel_grid tether_registration_vgicp)
