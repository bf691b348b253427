find_package(GTest REQUIRED)
include(GoogleTest)

# Real sensor data shared with CI (see ../shared/data/README.md).
get_filename_component(tether_default_data_dir "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
set(TETHER_SHARED_DATA_DIR "${tether_default_data_dir}" CACHE PATH "Folder with the shared real sensor data")

# tether_add_test(<name> SOURCES ... [LIBRARIES ...])
# A GoogleTest executable; each TEST becomes one CTest test. The executables live in the build
# tree's bin/ folder so that the host finds the modules next to them.
# tether_add_test(<name> SOURCES ... [LIBRARIES ...] [TIMEOUT s] [LABELS ...]): a GoogleTest
# executable; LABELS `integration` marks whole-scenario runs, which the sanitizer pass of CI
# leaves out (tools/test.sh --sanitize) and the Release pass runs.
function(tether_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBRARIES;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  tether_target_options(${name})
  target_link_libraries(${name} PRIVATE tether::core GTest::gtest GTest::gtest_main ${ARG_LIBRARIES})
  target_compile_definitions(${name} PRIVATE
    TETHER_SHARED_DATA_DIR="${TETHER_SHARED_DATA_DIR}"
    TETHER_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    TETHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TETHER_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  if(ARG_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${ARG_TIMEOUT})
  endif()
endfunction()

find_package(benchmark QUIET)

# tether_add_benchmark(<name> SOURCES ... [LIBRARIES ...]): a Google Benchmark executable, built
# with the tests, never run by CTest (speed is measured, not asserted).
function(tether_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES" ${ARGN})
  if(NOT TETHER_BUILD_BENCHMARKS OR NOT benchmark_FOUND)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  tether_target_options(${name})
  target_link_libraries(${name} PRIVATE tether::core benchmark::benchmark ${ARG_LIBRARIES})
  target_compile_definitions(${name} PRIVATE
    TETHER_SHARED_DATA_DIR="${TETHER_SHARED_DATA_DIR}"
    TETHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TETHER_BINARY_DIR="${PROJECT_BINARY_DIR}")
endfunction()


# Every tests/<area>/CMakeLists.txt and tests/<area>/<name>/CMakeLists.txt adds its own tests
# (bench/<name>/ for benchmarks).
file(GLOB test_dirs LIST_DIRECTORIES true RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}"
  "${CMAKE_CURRENT_SOURCE_DIR}/*" "${CMAKE_CURRENT_SOURCE_DIR}/*/*")
list(SORT test_dirs)
foreach(dir IN LISTS test_dirs)
  get_filename_component(parent "${dir}" DIRECTORY)
  # A folder whose parent has its own CMakeLists.txt is that parent's business.
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt" AND
     (parent STREQUAL "" OR NOT EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${parent}/CMakeLists.txt"))
    add_subdirectory(${dir})
  endif()
endforeach()
