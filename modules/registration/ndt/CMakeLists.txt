tether_add_module(registration ndt
  SOURCES src/ndt_backend.cpp
  LIBRARIES OpenMP::OpenMP_CXX
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../common")
# OpenMP's worker threads outlive the parallel regions; if the host unloaded this library (and
# with it libgomp) while they sleep, they would wake up in unmapped code. Never unload it.
target_link_options(tether_registration_ndt PRIVATE "LINKER:-z,nodelete")
