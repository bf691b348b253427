# Every modules/<kind>/<name>/CMakeLists.txt is one module (see tools/cmake/TetherModule.cmake).
# ros2_common is no module: code the ROS 2 modules compile in, so it comes first.
add_subdirectory(ros2_common)
file(GLOB module_dirs LIST_DIRECTORIES true RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/*/*")
list(SORT module_dirs)
foreach(dir IN LISTS module_dirs)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
