# Every plugins/<name>/CMakeLists.txt is one factor plugin; plugins/template/ is a project of its
# own that users copy, built out of tree against the installed SDK (tests/install).
file(GLOB plugin_dirs LIST_DIRECTORIES true RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/*")
list(REMOVE_ITEM plugin_dirs template)
list(SORT plugin_dirs)
foreach(dir IN LISTS plugin_dirs)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
