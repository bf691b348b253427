# sink/ros2 and source/ros2 against an independent DDS: a test peer on eProsima Fast DDS (libfastrtps-dev), its
# message types made by fastddsgen from the same ROS 2 IDL at build time.
if(NOT TETHER_HAVE_CYCLONEDDS OR NOT TARGET tether_sink_ros2 OR NOT TARGET tether_source_ros2)
  return()
endif()
tether_add_test(ros2_conventions_test SOURCES ros2_conventions_test.cpp LIBRARIES tether_ros2_messages LABELS unit)
tether_add_test(ros2_type_hash_test SOURCES ros2_type_hash_test.cpp LIBRARIES tether_ros2_messages LABELS unit)
# The endpoints' USER_DATA as a Cyclone participant discovers them (no Fast DDS needed).
tether_add_test(ros2_user_data_test SOURCES ros2_user_data_test.cpp LIBRARIES tether_ros2_messages LABELS integration
                TIMEOUT 300)
add_dependencies(ros2_user_data_test tether_cli tether_sink_ros2 tether_source_ros2 tether_source_sim tether_sink_trajectory
                 tether_registration_vgicp tether_preprocess_crop tether_preprocess_voxel_grid)

find_package(fastrtps CONFIG QUIET)
find_package(fastcdr CONFIG QUIET)
find_program(FASTDDSGEN fastddsgen)
if(NOT fastrtps_FOUND OR NOT fastcdr_FOUND OR NOT FASTDDSGEN)
  message(STATUS "ros2_dds_test: skipped (needs libfastrtps-dev fastddsgen)")
  return()
endif()
set(generated "${CMAKE_CURRENT_BINARY_DIR}/fastdds")
set(generated_sources "${generated}/ros2_messages.cxx" "${generated}/ros2_messagesPubSubTypes.cxx")
add_custom_command(
  OUTPUT ${generated_sources} "${generated}/ros2_messages.h" "${generated}/ros2_messagesPubSubTypes.h"
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${generated}"
  COMMAND "${FASTDDSGEN}" -replace -d "${generated}" "${TETHER_ROS2_IDL}"
  DEPENDS "${TETHER_ROS2_IDL}"
  COMMENT "fastddsgen: ROS 2 message types for Fast DDS")
# Generated code, built as it comes (not under tether's warnings).
add_executable(ros2_peer ros2_peer.cpp ${generated_sources})
target_include_directories(ros2_peer SYSTEM PRIVATE "${generated}")
target_link_libraries(ros2_peer PRIVATE fastrtps fastcdr)
set_target_properties(ros2_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")

tether_add_test(ros2_dds_test SOURCES ros2_dds_test.cpp LIBRARIES nlohmann_json::nlohmann_json LABELS integration
                TIMEOUT 300)
add_dependencies(ros2_dds_test ros2_peer tether_sink_ros2 tether_source_ros2 tether_source_dataset tether_source_sim tether_sink_trajectory tether_sink_jsonl
                 tether_registration_vgicp tether_preprocess_crop tether_preprocess_voxel_grid tether_global_bbs4d tether_cli)
