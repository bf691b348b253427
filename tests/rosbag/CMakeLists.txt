# source/rosbag against bags written by ROS's own Python rosbag (python3-rosbag).
if(NOT TETHER_HAVE_ROSBAG)
  return()
endif()
execute_process(COMMAND /usr/bin/python3 -c "import rosbag, sensor_msgs.msg, nav_msgs.msg, tf2_msgs.msg"
                RESULT_VARIABLE python_rosbag_missing OUTPUT_QUIET ERROR_QUIET)
if(python_rosbag_missing)
  message(STATUS "rosbag_source_test: skipped (needs python3-rosbag python3-sensor-msgs python3-nav-msgs python3-tf2-msgs)")
  return()
endif()
tether_add_test(rosbag_source_test SOURCES rosbag_source_test.cpp LABELS unit data)
add_dependencies(rosbag_source_test tether_source_rosbag tether_source_dataset tether_source_sim tether_cli)
tether_add_test(rosbag_bad_input_test SOURCES rosbag_bad_input_test.cpp LABELS unit)
add_dependencies(rosbag_bad_input_test tether_source_rosbag tether_cli)
# GCC 12 warns, falsely, inside std::regex's automaton at -O1 with the sanitizers
# (-Wmaybe-uninitialized in std::function's move): not this test's code.
target_compile_options(rosbag_bad_input_test PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
