# libFuzzer targets for the recorded-data readers: built with clang when TETHER_FUZZ is on (in a
# build folder of their own: tools/fuzz.sh), never part of the normal build or of CTest. Each
# compiles the reader's sources itself (the modules stay shared libraries that depend on the SDK
# only), with what of the SDK they use:
#   fuzz_mcap   the MCAP reader (source/rosbag2 storage.cpp), then the messages it gives
#   fuzz_db3    the SQLite 3 reader, the same on a fuzzed .db3 file
#   fuzz_cdr    CDR decoding of PointCloud2, Imu, Odometry and PoseStamped (messages.hpp)
#   fuzz_ros1   a ROS 1 bag as source/rosbag reads it: bag_reader.cpp, then ros1_messages.hpp
#   fuzz_cloud  decode_packed_cloud (the SDK's PointCloud2 fields)
#   fuzz_ouster an Ouster capture as source/ouster reads it: pcap records, then the packets
#   fuzz_cloud_file     read_point_cloud: PCD (ascii, binary, binary_compressed), PLY (ascii,
#                       binary little/big endian), KITTI .bin; a format byte, then the file
#   fuzz_text           the IMU CSV (two column maps), TUM and KITTI trajectory readers
#   fuzz_pipeline       a pipeline file as `tether check` reads it: load_pipeline, check_pipeline
#   fuzz_scenario       the simulator's scenario YAML (source/sim parse_scenario)
#   fuzz_vgicp_cache    the map cache's framing, then vgicp's load_target, then an evaluation
#   fuzz_ndt_cache      the same with ndt
#   fuzz_global_cache   the global localizers' pyramid cache (bbs2d with its ground field, bbs4d)
#
# What the fuzzers found is replayed in the normal suite: regression_test.cpp reads
# tests/data/fuzz/<target>/ (the minimized inputs) through the product's readers.
if(NOT TETHER_FUZZ)
  tether_add_test(fuzz_regression_test SOURCES regression_test.cpp LABELS unit)
  target_include_directories(fuzz_regression_test PRIVATE "${PROJECT_SOURCE_DIR}/modules/global/common")
  add_dependencies(fuzz_regression_test tether_registration_vgicp tether_registration_ndt)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TETHER_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14; tools/fuzz.sh does it)")
endif()

set(sdk_sources "${PROJECT_SOURCE_DIR}/core/src/sdk/status.cpp" "${PROJECT_SOURCE_DIR}/core/src/sdk/types.cpp"
  "${PROJECT_SOURCE_DIR}/core/src/sdk/point_fields.cpp" "${PROJECT_SOURCE_DIR}/core/src/sdk/recording_file.cpp")
set(rosbag2_dir "${PROJECT_SOURCE_DIR}/modules/source/rosbag2")
set(rosbag_dir "${PROJECT_SOURCE_DIR}/modules/source/rosbag")

# tether_add_fuzzer(<name> SOURCES ... [LIBRARIES ...] [INCLUDES ...] [SYSTEM_INCLUDES ...])
function(tether_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES;INCLUDES;SYSTEM_INCLUDES;DEFINITIONS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} ${sdk_sources})
  tether_target_options(${name})
  set(flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_compile_options(${name} PRIVATE ${flags})
  target_link_options(${name} PRIVATE ${flags})
  # The libFuzzer convention for "checksums off": the readers skip what a fuzzer cannot forge.
  target_compile_definitions(${name} PRIVATE FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION ${ARG_DEFINITIONS})
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/core/include" "${PROJECT_BINARY_DIR}/include"
    "${CMAKE_CURRENT_SOURCE_DIR}" "${PROJECT_SOURCE_DIR}/modules/common/ros_messages"
    "${PROJECT_SOURCE_DIR}/modules/registration/common" ${ARG_INCLUDES})
  if(ARG_SYSTEM_INCLUDES)
    target_include_directories(${name} SYSTEM PRIVATE ${ARG_SYSTEM_INCLUDES})
  endif()
  target_link_libraries(${name} PRIVATE Eigen3::Eigen spdlog::spdlog ${ARG_LIBRARIES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/fuzz")
  add_dependencies(tether_fuzzers ${name})
endfunction()

add_custom_target(tether_fuzzers)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FUZZ_ROSBAG2_DEPS IMPORTED_TARGET sqlite3 libzstd liblz4 zlib)
if(FUZZ_ROSBAG2_DEPS_FOUND)
  tether_add_fuzzer(fuzz_mcap SOURCES fuzz_storage.cpp "${rosbag2_dir}/storage.cpp" INCLUDES "${rosbag2_dir}"
    LIBRARIES PkgConfig::FUZZ_ROSBAG2_DEPS DEFINITIONS TETHER_FUZZ_EXTENSION=".mcap")
  tether_add_fuzzer(fuzz_db3 SOURCES fuzz_storage.cpp "${rosbag2_dir}/storage.cpp" INCLUDES "${rosbag2_dir}"
    LIBRARIES PkgConfig::FUZZ_ROSBAG2_DEPS DEFINITIONS TETHER_FUZZ_EXTENSION=".db3")
endif()
tether_add_fuzzer(fuzz_cdr SOURCES fuzz_cdr.cpp INCLUDES "${rosbag2_dir}")
tether_add_fuzzer(fuzz_cloud SOURCES fuzz_cloud.cpp)
include(TetherRosbag)
if(TETHER_ROS1_READER_FOUND)
  tether_add_fuzzer(fuzz_ros1 SOURCES fuzz_ros1.cpp "${rosbag_dir}/bag_reader.cpp" INCLUDES "${rosbag_dir}"
    SYSTEM_INCLUDES ${TETHER_ROS1_READER_INCLUDE_DIRS} LIBRARIES ${TETHER_ROS1_READER_LIBRARIES})
endif()
# The Ouster capture reader: pcap/pcapng records, IP reassembly, and the packets' decoding and
# batching into frames, with the OS1-128 metadata of tests/data (the JSON is parsed once).
find_package(yaml-cpp REQUIRED)
set(ouster_dir "${PROJECT_SOURCE_DIR}/modules/source/ouster")
tether_add_fuzzer(fuzz_ouster SOURCES fuzz_ouster.cpp "${ouster_dir}/pcap_reader.cpp" "${ouster_dir}/ouster_packets.cpp"
  "${ouster_dir}/ouster_metadata.cpp" "${PROJECT_SOURCE_DIR}/core/src/sdk/config.cpp" INCLUDES "${ouster_dir}"
  LIBRARIES yaml-cpp DEFINITIONS TETHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The SDK's file readers and the caches read back from disk.
set(sdk_dir "${PROJECT_SOURCE_DIR}/core/src/sdk")
tether_add_fuzzer(fuzz_cloud_file SOURCES fuzz_cloud_file.cpp "${sdk_dir}/io_cloud.cpp" "${sdk_dir}/io_ply.cpp")
tether_add_fuzzer(fuzz_text SOURCES fuzz_text.cpp "${sdk_dir}/io_text.cpp")
# load_pipeline and check_pipeline with a host that finds no module: the core sections are checked
# against their parameter tables, a module section up to its module's name (fuzz_pipeline.cpp).
tether_add_fuzzer(fuzz_pipeline SOURCES fuzz_pipeline.cpp "${PROJECT_SOURCE_DIR}/core/src/pipeline.cpp"
  "${PROJECT_SOURCE_DIR}/core/src/host.cpp" "${sdk_dir}/config.cpp" "${sdk_dir}/params.cpp" "${sdk_dir}/module.cpp"
  "${sdk_dir}/pose_config.cpp" INCLUDES "${PROJECT_SOURCE_DIR}/core/src" "${PROJECT_SOURCE_DIR}/core/engine/include"
  LIBRARIES yaml-cpp ${CMAKE_DL_LIBS})
set(sim_dir "${PROJECT_SOURCE_DIR}/modules/source/sim")
tether_add_fuzzer(fuzz_scenario SOURCES fuzz_scenario.cpp "${sim_dir}/scenario.cpp" "${sim_dir}/sensor.cpp" "${sdk_dir}/config.cpp"
  "${sdk_dir}/params.cpp" "${sdk_dir}/io_text.cpp" "${sdk_dir}/pose_config.cpp" INCLUDES "${sim_dir}" LIBRARIES yaml-cpp)
# One target per registration backend: each module's source defines the one module entry point.
find_package(OpenMP REQUIRED)
set(cache_sources "${sdk_dir}/cache_file.cpp" "${sdk_dir}/config.cpp" "${sdk_dir}/params.cpp" "${sdk_dir}/registration.cpp"
  "${sdk_dir}/surface_layers.cpp"
  "${sdk_dir}/module.cpp")
tether_add_fuzzer(fuzz_vgicp_cache SOURCES fuzz_map_cache.cpp "${PROJECT_SOURCE_DIR}/modules/registration/vgicp/src/vgicp_backend.cpp"
  ${cache_sources} INCLUDES "${PROJECT_SOURCE_DIR}/modules/registration/vgicp/src" LIBRARIES yaml-cpp OpenMP::OpenMP_CXX
  DEFINITIONS TETHER_FUZZ_MODULE="vgicp")
tether_add_fuzzer(fuzz_ndt_cache SOURCES fuzz_map_cache.cpp "${PROJECT_SOURCE_DIR}/modules/registration/ndt/src/ndt_backend.cpp"
  ${cache_sources} INCLUDES "${PROJECT_SOURCE_DIR}/modules/registration/ndt/src" LIBRARIES yaml-cpp OpenMP::OpenMP_CXX
  DEFINITIONS TETHER_FUZZ_MODULE="ndt")
tether_add_fuzzer(fuzz_global_cache SOURCES fuzz_global_cache.cpp "${sdk_dir}/cache_file.cpp" "${sdk_dir}/config.cpp"
  "${sdk_dir}/params.cpp" INCLUDES "${PROJECT_SOURCE_DIR}/modules/global/common" LIBRARIES yaml-cpp)
