# source/ros1: live sensor_msgs/PointCloud2 and Imu from a ROS 1 master, through Debian's roscpp.
include(TetherRoscpp)
if(NOT TETHER_ROSCPP_FOUND)
  message(STATUS "source/ros1: skipped (needs libroscpp-dev libsensor-msgs-dev libtf2-ros-dev libstd-srvs-dev; tools/setup.sh --deps)")
  return()
endif()
tether_add_module(source ros1 SOURCES ros1_source.cpp LIBRARIES ${TETHER_ROSCPP_LIBRARIES}
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../../common/ros1")
target_include_directories(tether_source_ros1 SYSTEM PRIVATE ${TETHER_ROSCPP_INCLUDE_DIRS})  # their warnings are not ours
set(TETHER_HAVE_ROS1 ON CACHE INTERNAL "source/ros1 is built")
