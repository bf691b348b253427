# sink/foxglove: its WebSocket layer against a raw-socket client (unit), and the whole sink against
# the Foxglove protocol's own client library (@foxglove/ws-protocol from npm, run with Node.js;
# tests/foxglove/package.json, installed by tools/setup.sh).
find_package(OpenSSL COMPONENTS Crypto)  # imported targets are the finding folder's: again here
if(NOT TARGET tether_sink_foxglove OR NOT TARGET OpenSSL::Crypto)
  return()
endif()
tether_add_test(foxglove_test SOURCES websocket_server_test.cpp foxglove_protocol_test.cpp
                "${PROJECT_SOURCE_DIR}/modules/sink/foxglove/websocket_server.cpp"
                LIBRARIES OpenSSL::Crypto nlohmann_json::nlohmann_json LABELS unit TIMEOUT 120)
target_include_directories(foxglove_test PRIVATE "${PROJECT_SOURCE_DIR}/modules/sink/foxglove"
                           "${PROJECT_SOURCE_DIR}/modules/common/foxglove")
add_dependencies(foxglove_test tether_sink_foxglove)
find_program(NODE node)
if(NOT NODE OR NOT EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/node_modules/@foxglove/ws-protocol")
  message(STATUS "foxglove_sink_test: skipped (needs node and `npm ci --prefix tests/foxglove`; tools/setup.sh --deps)")
  return()
endif()
tether_add_test(foxglove_sink_test SOURCES foxglove_sink_test.cpp LIBRARIES nlohmann_json::nlohmann_json
                LABELS integration TIMEOUT 300)
target_compile_definitions(foxglove_sink_test PRIVATE TETHER_NODE="${NODE}")
add_dependencies(foxglove_sink_test tether_sink_foxglove tether_sink_trajectory tether_source_sim tether_preprocess_crop
                 tether_preprocess_voxel_grid tether_registration_vgicp tether_cli)
