# PCL (normals, FPFH, k-d trees) is used by features.cpp alone; its headers are slow to compile,
# so the rest of the module never includes them. PCL's config needs the C language (see the top).
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search features)
tether_add_module(global fpfh_ransac
  SOURCES src/fpfh_ransac.cpp src/features.cpp
  LIBRARIES ${PCL_LIBRARIES} OpenMP::OpenMP_CXX
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../common")
target_include_directories(tether_global_fpfh_ransac SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(tether_global_fpfh_ransac PRIVATE ${PCL_DEFINITIONS})
