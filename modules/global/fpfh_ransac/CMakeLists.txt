# PCL (normals, FPFH, k-d trees) is used by features.cpp alone; its headers are slow to compile,
# so the rest of the module never includes them. PCL's config needs the C language (see the top).
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search features)
tether_add_module(global fpfh_ransac
  SOURCES src/fpfh_ransac.cpp src/describe.cpp src/features.cpp
  LIBRARIES ${PCL_LIBRARIES} OpenMP::OpenMP_CXX
  INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/../common")
target_include_directories(tether_global_fpfh_ransac SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(tether_global_fpfh_ransac PRIVATE ${PCL_DEFINITIONS})
# PCL's objects free, in our inline destructors, Eigen matrices that libpcl allocated. libpcl was
# built taking glibc's malloc as aligned (Eigen's EIGEN_MALLOC_ALREADY_ALIGNED); Eigen turns that
# off under AddressSanitizer, so a sanitizer build would free them with Eigen's own aligned_free
# and read before the block (a heap-buffer-overflow in ~FPFHEstimation). features.cpp, the one
# file that touches PCL, takes malloc as aligned as libpcl does (16 bytes on amd64, both ways).
set_source_files_properties(src/features.cpp PROPERTIES COMPILE_DEFINITIONS EIGEN_MALLOC_ALREADY_ALIGNED=1)
