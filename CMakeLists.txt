cmake_minimum_required(VERSION 3.25)
# C is enabled because PCL's CMake config pulls VTK, whose MPI targets need MPI::MPI_C.
project(tether VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TETHER_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(TETHER_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TETHER_TSAN "Build with ThreadSanitizer (clang-14 and libomp, whose OpenMP synchronisation Archer shows it: tools/test.sh --tsan)" OFF)
option(TETHER_BUILD_TESTS "Build the tests" ON)
option(TETHER_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(TETHER_CCACHE "Compile through ccache when it is installed" ON)
option(TETHER_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; tools/fuzz.sh builds and runs them)" OFF)

# A clean clone rebuilds everything, and PCL, Ceres and Eigen make that about ten minutes on two
# cores: with ccache, what did not change since the last build on this machine is not compiled
# again (tools/test.sh sets CCACHE_BASEDIR so that clones in other folders share the cache).
if(TETHER_CCACHE)
  find_program(TETHER_CCACHE_PROGRAM ccache)
  if(TETHER_CCACHE_PROGRAM)
    set(CMAKE_C_COMPILER_LAUNCHER "${TETHER_CCACHE_PROGRAM}")
    set(CMAKE_CXX_COMPILER_LAUNCHER "${TETHER_CCACHE_PROGRAM}")
  endif()
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(GNUInstallDirs)
# The build tree mirrors the install layout, so the host finds modules relative to the binary
# in both places.
set(TETHER_MODULE_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/tether/modules")
set(TETHER_CONFIG_INSTALL_DIR "${CMAKE_INSTALL_DATADIR}/tether/config")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_BINDIR}")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
set(TETHER_MODULE_BUILD_DIR "${PROJECT_BINARY_DIR}/${TETHER_MODULE_INSTALL_DIR}")
# Installed binaries, and the libraries from lib/ itself, find libtether_sdk, libtether_factor_sdk
# and libtether_core through $ORIGIN/../lib; build-tree ones by their build rpath.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

if(TETHER_TSAN AND TETHER_SANITIZE)
  message(FATAL_ERROR "TETHER_TSAN and TETHER_SANITIZE exclude each other (ThreadSanitizer cannot run with AddressSanitizer)")
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/tools/cmake")
include(TetherCompileOptions)
include(TetherModule)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(Ceres 2.0 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)

add_subdirectory(core)
add_subdirectory(modules)
add_subdirectory(plugins)
add_subdirectory(tools)

if(TETHER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

install(DIRECTORY config/ DESTINATION "${TETHER_CONFIG_INSTALL_DIR}" PATTERN "*.in" EXCLUDE)

# The ROS 1 daemon as a systemd service: the unit, configured with the paths of the prefix it is
# installed into (`cmake --install --prefix` may name another than the configure's), and its
# environment file (ROS_MASTER_URI, the pipeline), which the administrator edits.
set(TETHER_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING "Where the systemd unit goes (relative: to the prefix)")
install(CODE "
  set(TETHER_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")
  set(TETHER_BINARY_DIR \"${PROJECT_BINARY_DIR}\")
  set(TETHER_SYSTEMD_UNIT_DIR \"${TETHER_SYSTEMD_UNIT_DIR}\")
  set(TETHER_BINDIR \"${CMAKE_INSTALL_BINDIR}\")")
install(SCRIPT tools/cmake/TetherInstallSystemd.cmake)
