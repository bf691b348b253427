# Every modules/<kind>/<name>/CMakeLists.txt is one module (see tools/cmake/TetherModule.cmake).
file(GLOB module_dirs LIST_DIRECTORIES true RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/*/*")
list(SORT module_dirs)
foreach(dir IN LISTS module_dirs)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
