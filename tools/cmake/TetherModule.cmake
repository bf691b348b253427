# tether_add_module(<kind> <name> SOURCES ... [LIBRARIES ...])
# Builds libtether_<kind>_<name>.so into the module folder of the build tree and installs it.
# A module links against the SDK only: tether::sdk, or for a factor plugin (kind `factor`)
# tether::factor_sdk, which adds Ceres (plus third-party libraries); never the engine
# (tether::core) and never another module.
function(tether_add_module kind name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES;INCLUDES" ${ARGN})
  set(target tether_${kind}_${name})
  if(DEFINED TETHER_MODULE_BUILD_DIR)
    set(output_dir "${TETHER_MODULE_BUILD_DIR}")
  else()
    set(output_dir "${CMAKE_CURRENT_BINARY_DIR}")  # out-of-tree module: point TETHER_MODULE_PATH here
  endif()
  add_library(${target} MODULE ${ARG_SOURCES})
  tether_target_options(${target})
  if(kind STREQUAL "factor")
    set(sdk tether::factor_sdk)
  else()
    set(sdk tether::sdk)
  endif()
  target_link_libraries(${target} PRIVATE ${sdk} ${ARG_LIBRARIES})
  if(ARG_INCLUDES)
    target_include_directories(${target} PRIVATE ${ARG_INCLUDES})
  endif()
  set_target_properties(${target} PROPERTIES
    PREFIX "lib"
    OUTPUT_NAME "tether_${kind}_${name}"
    LIBRARY_OUTPUT_DIRECTORY "${output_dir}"
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    INSTALL_RPATH "$ORIGIN/../..")
  install(TARGETS ${target} LIBRARY DESTINATION "${TETHER_MODULE_INSTALL_DIR}")
endfunction()
