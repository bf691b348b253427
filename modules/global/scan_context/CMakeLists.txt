tether_add_module(global scan_context
  SOURCES src/scan_context.cpp src/descriptor.cpp
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../common")
