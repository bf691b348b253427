# The ROS 1 daemon (source/ros1, sink/ros1) against a real rosmaster and ROS's own rospy.
if(NOT TETHER_HAVE_ROS1 OR NOT TETHER_HAVE_ROSBAG)
  return()
endif()
find_program(ROSMASTER rosmaster)
execute_process(COMMAND /usr/bin/python3 -c "import rospy, rosbag, nav_msgs.msg, diagnostic_msgs.msg, tf2_msgs.msg, std_srvs.srv"
                RESULT_VARIABLE python_ros_missing OUTPUT_QUIET ERROR_QUIET)
if(NOT ROSMASTER OR python_ros_missing)
  message(STATUS "ros1_live_test: skipped (needs ros-core python3-rospy python3-rosbag python3-diagnostic-msgs python3-std-srvs)")
  return()
endif()
tether_add_test(ros1_live_test SOURCES ros1_live_test.cpp LIBRARIES nlohmann_json::nlohmann_json LABELS integration)
add_dependencies(ros1_live_test tether_source_ros1 tether_sink_ros1 tether_source_rosbag tether_source_sim
                 tether_recorder_rosbag tether_cli)
