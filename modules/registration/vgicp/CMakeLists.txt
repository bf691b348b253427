tether_add_module(registration vgicp
  SOURCES src/vgicp_backend.cpp
  LIBRARIES OpenMP::OpenMP_CXX)
