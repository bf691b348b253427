# sink/foxglove: a Foxglove WebSocket server; SHA-1 for the WebSocket handshake from OpenSSL's libcrypto.
find_package(OpenSSL COMPONENTS Crypto)
if(NOT OpenSSL_FOUND)
  message(STATUS "sink/foxglove: skipped (needs OpenSSL's libcrypto: libssl-dev)")
  return()
endif()
tether_add_module(sink foxglove SOURCES foxglove_sink.cpp websocket_server.cpp
                  LIBRARIES nlohmann_json::nlohmann_json OpenSSL::Crypto)
