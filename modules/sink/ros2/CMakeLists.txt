# sink/ros2: poses with covariance, TF and diagnostics as ROS 2 topics, over Cyclone DDS (no ROS 2
# installation: the message types come from ros2_common).
if(NOT TETHER_HAVE_CYCLONEDDS)
  message(STATUS "sink/ros2: skipped (needs cyclonedds-dev cyclonedds-tools)")
  return()
endif()
tether_add_module(sink ros2 SOURCES ros2_sink.cpp LIBRARIES tether_ros2_messages)
