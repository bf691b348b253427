# source/rosbag2 against ROS 2 bags written by Foxglove's MCAP writer and ROS 2 CDR serializer
# (npm, tests/rosbag2/package.json; tools/setup.sh installs them) and Python's sqlite3.
if(NOT TETHER_HAVE_ROSBAG2)
  return()
endif()
# The reader's CRC-32 against zlib's: storage.cpp compiled in (it is the module's, not the SDK's).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CRC_TEST_DEPS IMPORTED_TARGET sqlite3 libzstd liblz4 zlib)
tether_add_test(rosbag2_crc32_test SOURCES crc32_test.cpp "${PROJECT_SOURCE_DIR}/modules/source/rosbag2/storage.cpp"
                LIBRARIES PkgConfig::CRC_TEST_DEPS LABELS unit)
target_include_directories(rosbag2_crc32_test PRIVATE "${PROJECT_SOURCE_DIR}/modules/source/rosbag2")
find_program(NODE node)
if(NOT NODE OR NOT EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/node_modules/@mcap/core")
  message(STATUS "rosbag2_source_test: skipped (needs node and `npm ci --prefix tests/rosbag2`; tools/setup.sh --deps)")
  return()
endif()
tether_add_test(rosbag2_source_test SOURCES rosbag2_source_test.cpp LABELS unit data)
target_compile_definitions(rosbag2_source_test PRIVATE TETHER_NODE="${NODE}")
add_dependencies(rosbag2_source_test tether_source_rosbag2 tether_source_dataset tether_source_sim tether_cli)
tether_add_test(rosbag2_bad_input_test SOURCES rosbag2_bad_input_test.cpp LABELS unit)
target_compile_definitions(rosbag2_bad_input_test PRIVATE TETHER_NODE="${NODE}")
add_dependencies(rosbag2_bad_input_test tether_source_rosbag2 tether_cli)
# GCC 12 warns, falsely, inside std::regex's automaton at -O1 with the sanitizers
# (-Wmaybe-uninitialized in std::function's move): not this test's code.
target_compile_options(rosbag2_bad_input_test PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
