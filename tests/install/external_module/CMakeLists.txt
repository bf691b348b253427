# A module built outside the tree against an installed tether, the way users build theirs.
cmake_minimum_required(VERSION 3.25)
project(tether_external_module LANGUAGES C CXX)
find_package(tether REQUIRED)
tether_add_module(preprocess mirror SOURCES mirror.cpp)
