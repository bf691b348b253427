# Debian's ROS 1 bag libraries (librosbag-storage-dev) and message headers (libsensor-msgs-dev,
# libnav-msgs-dev), for recorder/rosbag, which writes ROS 1 bags through them (source/rosbag reads
# them with its own reader: TETHER_ROS1_READER_* below). Their pkg-config files are
# broken on Debian 12 (an escaped prefix and a missing pluginlib.pc), so they are found directly.
# rosbag/bag.h includes pluginlib (for its encryptor plugins), whose Debian package installs its
# headers, and those of what it includes, one folder deeper.
#
# Sets TETHER_ROSBAG_FOUND, TETHER_ROSBAG_INCLUDE_DIRS (include them as SYSTEM: their warnings are
# not ours) and TETHER_ROSBAG_LIBRARIES in the including scope (include it where they are used).

set(TETHER_ROSBAG_INCLUDE_DIRS)
foreach(header IN ITEMS rosbag/bag.h pluginlib/class_loader.hpp class_loader/class_loader.hpp rcpputils/shared_library.hpp
                        rcutils/types.h ament_index_cpp/get_package_prefix.hpp sensor_msgs/PointCloud2.h nav_msgs/Odometry.h
                        tf2_msgs/TFMessage.h)
  string(MAKE_C_IDENTIFIER "${header}" var)
  get_filename_component(suffix "${header}" DIRECTORY)
  find_path(ROSBAG_INCLUDE_${var} ${header} PATH_SUFFIXES ${suffix})
  list(APPEND TETHER_ROSBAG_INCLUDE_DIRS ${ROSBAG_INCLUDE_${var}})
endforeach()
list(REMOVE_DUPLICATES TETHER_ROSBAG_INCLUDE_DIRS)
set(TETHER_ROSBAG_LIBRARIES)
foreach(lib IN ITEMS rosbag_storage roscpp_serialization rostime cpp_common console_bridge roslz4 bz2)
  find_library(ROSBAG_LIB_${lib} ${lib})
  list(APPEND TETHER_ROSBAG_LIBRARIES ${ROSBAG_LIB_${lib}})
endforeach()
find_package(Boost COMPONENTS filesystem QUIET)
if("${TETHER_ROSBAG_INCLUDE_DIRS}" MATCHES "NOTFOUND" OR "${TETHER_ROSBAG_LIBRARIES}" MATCHES "NOTFOUND" OR NOT Boost_FOUND)
  set(TETHER_ROSBAG_FOUND OFF)
else()
  set(TETHER_ROSBAG_FOUND ON)
  list(APPEND TETHER_ROSBAG_LIBRARIES Boost::filesystem)
endif()

# What source/rosbag's own reader needs (bag_reader.cpp: no rosbag_storage, no roscpp): the chunk
# decompressors, liblz4-dev (rosbag's roslz4 writes LZ4 frames, which liblz4 reads) and libbz2-dev.
# Sets TETHER_ROS1_READER_FOUND, TETHER_ROS1_READER_INCLUDE_DIRS and TETHER_ROS1_READER_LIBRARIES.
find_path(ROS1_READER_INCLUDE_LZ4 lz4frame.h)
find_path(ROS1_READER_INCLUDE_BZ2 bzlib.h)
find_library(ROS1_READER_LIB_LZ4 lz4)
set(TETHER_ROS1_READER_INCLUDE_DIRS ${ROS1_READER_INCLUDE_LZ4} ${ROS1_READER_INCLUDE_BZ2})
list(REMOVE_DUPLICATES TETHER_ROS1_READER_INCLUDE_DIRS)
set(TETHER_ROS1_READER_LIBRARIES ${ROS1_READER_LIB_LZ4} ${ROSBAG_LIB_bz2})
if("${TETHER_ROS1_READER_INCLUDE_DIRS};${TETHER_ROS1_READER_LIBRARIES}" MATCHES "NOTFOUND")
  set(TETHER_ROS1_READER_FOUND OFF)
else()
  set(TETHER_ROS1_READER_FOUND ON)
endif()
