# A factor plugin of your own, built against an installed tether. Copy this folder, rename the
# plugin, and:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/usr/local && cmake --build build
#   TETHER_MODULE_PATH=$PWD/build tether modules --kind factor
# then list it in a pipeline's `factors:` (see the README's factor plugins section).
cmake_minimum_required(VERSION 3.25)
project(tether_factor_template LANGUAGES C CXX)
find_package(tether REQUIRED)

tether_add_module(factor heading_prior SOURCES heading_prior.cpp)
