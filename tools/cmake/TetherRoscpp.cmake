# Debian's ROS 1 client library (libroscpp-dev) and the message headers the live ROS 1 modules use
# (libsensor-msgs-dev, libnav-msgs-dev, libgeometry-msgs-dev, libtf2-ros-dev,
# libdiagnostic-msgs-dev, libstd-srvs-dev), found directly: their pkg-config files are broken on Debian 12 (see
# TetherRosbag.cmake). Sets TETHER_ROSCPP_FOUND, TETHER_ROSCPP_INCLUDE_DIRS (include them as
# SYSTEM) and TETHER_ROSCPP_LIBRARIES in the including scope.

set(TETHER_ROSCPP_INCLUDE_DIRS)
foreach(header IN ITEMS ros/ros.h sensor_msgs/PointCloud2.h sensor_msgs/Imu.h nav_msgs/Odometry.h
                        geometry_msgs/PoseWithCovarianceStamped.h tf2_ros/transform_broadcaster.h tf2_ros/buffer.h
                        diagnostic_msgs/DiagnosticArray.h std_srvs/Trigger.h)
  string(MAKE_C_IDENTIFIER "${header}" var)
  find_path(ROSCPP_INCLUDE_${var} ${header})
  list(APPEND TETHER_ROSCPP_INCLUDE_DIRS ${ROSCPP_INCLUDE_${var}})
endforeach()
list(REMOVE_DUPLICATES TETHER_ROSCPP_INCLUDE_DIRS)
set(TETHER_ROSCPP_LIBRARIES)
foreach(lib IN ITEMS roscpp roscpp_serialization rostime xmlrpcpp rosconsole cpp_common tf2_ros tf2)
  find_library(ROSCPP_LIB_${lib} ${lib})
  list(APPEND TETHER_ROSCPP_LIBRARIES ${ROSCPP_LIB_${lib}})
endforeach()
find_package(Boost QUIET)
if("${TETHER_ROSCPP_INCLUDE_DIRS}" MATCHES "NOTFOUND" OR "${TETHER_ROSCPP_LIBRARIES}" MATCHES "NOTFOUND" OR NOT Boost_FOUND)
  set(TETHER_ROSCPP_FOUND OFF)
else()
  set(TETHER_ROSCPP_FOUND ON)
endif()
