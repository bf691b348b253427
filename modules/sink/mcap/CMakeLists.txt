# sink/mcap: what sink/foxglove shows, recorded to an MCAP file. Compiled in: the MCAP writer
# (modules/common/mcap; zstd and lz4 chunks: libzstd-dev, liblz4-dev, zlib1g-dev) and the
# Foxglove messages (modules/common/foxglove).
find_package(PkgConfig REQUIRED)
pkg_check_modules(MCAP_SINK_DEPS IMPORTED_TARGET libzstd liblz4 zlib)
if(NOT MCAP_SINK_DEPS_FOUND)
  message(STATUS "sink/mcap: skipped (needs libzstd-dev liblz4-dev zlib1g-dev; tools/setup.sh --deps)")
  return()
endif()
set(common "${CMAKE_CURRENT_SOURCE_DIR}/../../common")
tether_add_module(sink mcap SOURCES mcap_sink.cpp "${common}/mcap/mcap_writer.cpp" "${common}/foxglove/messages.cpp"
  LIBRARIES PkgConfig::MCAP_SINK_DEPS nlohmann_json::nlohmann_json INCLUDES "${common}/mcap" "${common}/foxglove")
