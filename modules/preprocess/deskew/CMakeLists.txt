tether_add_module(preprocess deskew
  SOURCES deskew.cpp
  LIBRARIES OpenMP::OpenMP_CXX)
# libgomp's worker threads outlive the parallel regions: never unload this library (see vgicp).
target_link_options(tether_preprocess_deskew PRIVATE "LINKER:-z,nodelete")
