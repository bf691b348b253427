# recorder/rosbag2: ROS 2 bags as MCAP files, our own CDR writer and the MCAP writer it shares with
# sink/mcap (modules/common/mcap, compiled in); zstd and lz4 chunks (libzstd-dev, liblz4-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(MCAP_WRITER_DEPS IMPORTED_TARGET libzstd liblz4 zlib)
if(NOT MCAP_WRITER_DEPS_FOUND)
  message(STATUS "recorder/rosbag2: skipped (needs libzstd-dev liblz4-dev zlib1g-dev; tools/setup.sh --deps)")
  return()
endif()
set(common "${CMAKE_CURRENT_SOURCE_DIR}/../../common/mcap")
tether_add_module(recorder rosbag2 SOURCES rosbag2_recorder.cpp "${common}/mcap_writer.cpp"
  LIBRARIES PkgConfig::MCAP_WRITER_DEPS INCLUDES "${common}")
