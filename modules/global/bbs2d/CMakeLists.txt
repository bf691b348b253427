tether_add_module(global bbs2d
  SOURCES src/bbs2d.cpp
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../common")
