find_package(octomap REQUIRED)

# The simulator's internals, as a static library so that the tests can reach them; the module is
# a thin Source on top.
add_library(tether_sim_internal STATIC
  scenario.cpp sensor.cpp simulator.cpp spline.cpp trajectory.cpp world.cpp world_octomap.cpp worlds.cpp)
tether_target_options(tether_sim_internal)
target_include_directories(tether_sim_internal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(tether_sim_internal PUBLIC tether::sdk ${OCTOMAP_LIBRARIES} OpenMP::OpenMP_CXX ${CMAKE_DL_LIBS})
target_compile_definitions(tether_sim_internal PRIVATE
  TETHER_OCTOMAP_SONAME="liboctomap.so.${OCTOMAP_MAJOR_VERSION}.${OCTOMAP_MINOR_VERSION}")
set_target_properties(tether_sim_internal PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

tether_add_module(source sim SOURCES sim_source.cpp LIBRARIES tether_sim_internal)
target_compile_definitions(tether_source_sim PRIVATE
  TETHER_SIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/config/scenarios"
  TETHER_SIM_INSTALL_SCENARIO_DIR="${CMAKE_INSTALL_PREFIX}/${TETHER_CONFIG_INSTALL_DIR}/scenarios")
