# The registration conformance suite as a backend built elsewhere runs it: against an installed
# tether, through tether_add_registration_conformance(). Here it runs on the installed ndt (a
# backend of your own is found the same way, through TETHER_MODULE_PATH).
cmake_minimum_required(VERSION 3.25)
project(tether_external_backend_test LANGUAGES C CXX)
find_package(tether REQUIRED)
add_executable(conformance_test conformance_test.cpp)
tether_add_registration_conformance(conformance_test)
