# sink/foxglove: a Foxglove WebSocket server; SHA-1 for the WebSocket handshake from OpenSSL's libcrypto.
# The messages are modules/common/foxglove's (compiled in; sink/mcap records the same ones).
find_package(OpenSSL COMPONENTS Crypto)
if(NOT OpenSSL_FOUND)
  message(STATUS "sink/foxglove: skipped (needs OpenSSL's libcrypto: libssl-dev)")
  return()
endif()
set(common "${CMAKE_CURRENT_SOURCE_DIR}/../../common/foxglove")
tether_add_module(sink foxglove SOURCES foxglove_sink.cpp websocket_server.cpp "${common}/messages.cpp"
                  LIBRARIES nlohmann_json::nlohmann_json OpenSSL::Crypto INCLUDES "${common}")
