tether_add_module(global bbs4d
  SOURCES src/bbs4d.cpp
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../common")
