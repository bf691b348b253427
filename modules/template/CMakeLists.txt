# A tether module of your own, built against an installed tether (the SDK headers and
# tether_add_module come with find_package). Copy this folder, rename the module, and:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/usr/local && cmake --build build
#   TETHER_MODULE_PATH=$PWD/build tether modules --kind preprocess
cmake_minimum_required(VERSION 3.25)
project(tether_module_template LANGUAGES C CXX)
find_package(tether REQUIRED)

# tether_add_module(<kind> <name> SOURCES ...): builds libtether_<kind>_<name>.so, the name the
# module host looks for, linked against tether::sdk alone (the headers under tether/, never
# tether/engine/); `install` puts it where the installed tether finds it without
# TETHER_MODULE_PATH.
tether_add_module(preprocess intensity_filter SOURCES intensity_filter.cpp)
