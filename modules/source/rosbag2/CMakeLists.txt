# source/rosbag2: ROS 2 bags without ROS 2: SQLite 3 (libsqlite3-dev) and MCAP with zstd and lz4
# chunks (libzstd-dev, liblz4-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ROSBAG2_DEPS IMPORTED_TARGET sqlite3 libzstd liblz4 zlib)
if(NOT ROSBAG2_DEPS_FOUND)
  message(STATUS "source/rosbag2: skipped (needs libsqlite3-dev libzstd-dev liblz4-dev zlib1g-dev; tools/setup.sh --deps)")
  return()
endif()
tether_add_module(source rosbag2 SOURCES rosbag2_source.cpp storage.cpp LIBRARIES PkgConfig::ROSBAG2_DEPS
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../../common/ros_messages")
set(TETHER_HAVE_ROSBAG2 ON CACHE INTERNAL "source/rosbag2 is built")
