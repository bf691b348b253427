# sink/ros1: poses with covariance, TF and diagnostics to a ROS 1 master, through Debian's roscpp.
include(TetherRoscpp)
if(NOT TETHER_ROSCPP_FOUND)
  message(STATUS "sink/ros1: skipped (needs libroscpp-dev libnav-msgs-dev libtf2-ros-dev libdiagnostic-msgs-dev)")
  return()
endif()
tether_add_module(sink ros1 SOURCES ros1_sink.cpp LIBRARIES ${TETHER_ROSCPP_LIBRARIES}
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../../common/ros1")
target_include_directories(tether_sink_ros1 SYSTEM PRIVATE ${TETHER_ROSCPP_INCLUDE_DIRS})
