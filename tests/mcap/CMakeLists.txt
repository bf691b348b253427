# sink/mcap: its errors (unit), and whole runs read back by Foxglove's own MCAP library under
# Node.js (@mcap/core, @foxglove/wasm-zstd and lz4js from tests/rosbag2/node_modules, which
# tools/setup.sh installs; the test skips, with one line, without them).
if(NOT TARGET tether_sink_mcap)
  return()
endif()
tether_add_test(mcap_sink_errors_test SOURCES mcap_sink_errors_test.cpp LABELS unit TIMEOUT 60)
add_dependencies(mcap_sink_errors_test tether_sink_mcap)
find_program(NODE node)
if(NOT NODE)
  set(NODE "")
endif()
tether_add_test(mcap_sink_test SOURCES mcap_sink_test.cpp LIBRARIES nlohmann_json::nlohmann_json LABELS integration TIMEOUT 300)
target_compile_definitions(mcap_sink_test PRIVATE TETHER_NODE="${NODE}")
add_dependencies(mcap_sink_test tether_sink_mcap tether_sink_trajectory tether_source_sim tether_preprocess_crop
                 tether_preprocess_voxel_grid tether_registration_vgicp tether_cli)
