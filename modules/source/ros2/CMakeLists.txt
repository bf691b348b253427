# source/ros2: live PointCloud2 and Imu from ROS 2 topics, over Cyclone DDS (no ROS 2 installation:
# the message types come from ros2_common).
if(NOT TETHER_HAVE_CYCLONEDDS)
  message(STATUS "source/ros2: skipped (needs cyclonedds-dev cyclonedds-tools)")
  return()
endif()
tether_add_module(source ros2 SOURCES ros2_source.cpp LIBRARIES tether_ros2_messages)
