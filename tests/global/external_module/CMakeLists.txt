# A global localizer built outside the tree against an installed tether, the way users build
# theirs: cmake -S . -B build -DCMAKE_PREFIX_PATH=<prefix>, then TETHER_MODULE_PATH=build.
# (tests/global/CMakeLists.txt also compiles map_centroid.cpp into a folder of its own, off the
# normal module path, for the host-level loading test.)
cmake_minimum_required(VERSION 3.25)
project(tether_external_global LANGUAGES C CXX)
find_package(tether REQUIRED)
tether_add_module(global map_centroid SOURCES map_centroid.cpp)
