# source/rosbag: ROS 1 bags with a reader of its own (bag_reader.cpp, ros1_messages.hpp): no ROS
# library, only the chunk decompressors liblz4-dev and libbz2-dev, found by
# tools/cmake/TetherRosbag.cmake. rosbag_storage is recorder/rosbag's alone (the independent
# writer that the tests read back).
include(TetherRosbag)
if(NOT TETHER_ROS1_READER_FOUND)
  message(STATUS "source/rosbag: skipped (needs liblz4-dev libbz2-dev; tools/setup.sh --deps)")
  return()
endif()
tether_add_module(source rosbag SOURCES rosbag_source.cpp bag_reader.cpp LIBRARIES ${TETHER_ROS1_READER_LIBRARIES}
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../../common/ros_messages")
target_include_directories(tether_source_rosbag SYSTEM PRIVATE ${TETHER_ROS1_READER_INCLUDE_DIRS})  # their warnings are not ours
set(TETHER_HAVE_ROSBAG ON CACHE INTERNAL "source/rosbag is built")
