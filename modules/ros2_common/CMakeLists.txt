# ros2_common: what the DDS modules (sink/ros2, source/ros2) share, compiled into each of them (a
# static library, not a module): the ROS 2 message types of ros2_messages.idl, made C by Cyclone
# DDS's idlc at build time, ros2_dds.hpp (topic names, QoS, stamps as ROS 2 has them) and
# type_hash.cpp (the types' REP 2011 hashes, for the endpoints' USER_DATA as Jazzy has it).
find_package(CycloneDDS 0.10 CONFIG QUIET)
find_program(TETHER_IDLC idlc)
if(NOT CycloneDDS_FOUND OR NOT TETHER_IDLC)
  message(STATUS "ros2_common: skipped, and with it sink/ros2 (needs cyclonedds-dev cyclonedds-tools; tools/setup.sh --deps)")
  set(TETHER_HAVE_CYCLONEDDS OFF CACHE INTERNAL "Cyclone DDS and idlc are there")
  return()
endif()
set(generated "${CMAKE_CURRENT_BINARY_DIR}/generated")
# -x final: ROS 2's messages are final types (XCDR1, no member headers); -t: no XTypes type
# information in discovery, as rmw_cyclonedds (Humble, Jazzy) sends none: matching is by type name.
add_custom_command(
  OUTPUT "${generated}/ros2_messages.c" "${generated}/ros2_messages.h"
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${generated}"
  COMMAND "${TETHER_IDLC}" -x final -t "-o${generated}" "${CMAKE_CURRENT_SOURCE_DIR}/ros2_messages.idl"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/ros2_messages.idl"
  COMMENT "idlc: ROS 2 message types for Cyclone DDS")
add_library(tether_ros2_messages STATIC "${generated}/ros2_messages.c" type_hash.cpp)
set_target_properties(tether_ros2_messages PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden
                                                      CXX_VISIBILITY_PRESET hidden)
tether_target_options(tether_ros2_messages)
target_include_directories(tether_ros2_messages SYSTEM PUBLIC "${generated}" "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(tether_ros2_messages PUBLIC CycloneDDS::ddsc)
set(TETHER_HAVE_CYCLONEDDS ON CACHE INTERNAL "Cyclone DDS and idlc are there")
set(TETHER_ROS2_IDL "${CMAKE_CURRENT_SOURCE_DIR}/ros2_messages.idl" CACHE INTERNAL "the ROS 2 message IDL")
