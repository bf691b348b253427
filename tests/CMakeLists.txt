find_package(GTest REQUIRED)
include(GoogleTest)

# Real sensor data shared with CI (see ../shared/data/README.md).
get_filename_component(tether_default_data_dir "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
set(TETHER_SHARED_DATA_DIR "${tether_default_data_dir}" CACHE PATH "Folder with the shared real sensor data")

# tether_add_test(<name> SOURCES ... LABELS unit|integration [data] [LIBRARIES ...] [TIMEOUT s])
# A GoogleTest executable; each TEST becomes one CTest test, labelled:
#   unit         one component on small inputs, seconds a test; `ctest -L unit` is the fast suite
#                (under 5 minutes in Release) and the sanitizer pass runs all of it;
#   integration  whole pipelines and scenarios: the Release pass runs them all, the sanitizer
#                pass the short ones that tools/test.sh names;
#   data         some of its tests read the shared real data (../shared/data, or
#                TETHER_SHARED_DATA_DIR) and skip, saying what is missing, where it is absent.
# The executables live in the build tree's bin/ folder so that the host finds the modules next
# to them. Tests include "common/test_data.hpp" for their input files.
function(tether_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBRARIES;LABELS" ${ARGN})
  set(kinds ${ARG_LABELS})
  list(FILTER kinds INCLUDE REGEX "^(unit|integration)$")
  list(LENGTH kinds kind_count)
  if(NOT kind_count EQUAL 1)
    message(FATAL_ERROR "tether_add_test(${name}): LABELS needs exactly one of unit, integration (got '${ARG_LABELS}')")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  tether_target_options(${name})
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/tests")
  target_link_libraries(${name} PRIVATE tether::core GTest::gtest GTest::gtest_main ${ARG_LIBRARIES})
  target_compile_definitions(${name} PRIVATE
    TETHER_SHARED_DATA_DIR="${TETHER_SHARED_DATA_DIR}"
    TETHER_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    TETHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TETHER_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_LIST ${name}_TESTS
    PROPERTIES TIMEOUT ${ARG_TIMEOUT})
  # The labels go on after discovery: a list value does not survive gtest_discover_tests'
  # PROPERTIES (it would set LABELS to the first label and take the next one for a property).
  set(label_script "${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake")
  file(WRITE "${label_script}"
    "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${ARG_LABELS}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${label_script}")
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
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/tests")
  target_link_libraries(${name} PRIVATE tether::core benchmark::benchmark ${ARG_LIBRARIES})
  target_compile_definitions(${name} PRIVATE
    TETHER_SHARED_DATA_DIR="${TETHER_SHARED_DATA_DIR}"
    TETHER_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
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
