find_package(CLI11 REQUIRED)

# The `tether` command line: one file per subcommand (tether/cmd_*.cpp), each registering itself.
file(GLOB cli_sources CONFIGURE_DEPENDS tether/*.cpp)
add_executable(tether_cli ${cli_sources})
tether_target_options(tether_cli)
set_target_properties(tether_cli PROPERTIES OUTPUT_NAME tether)
target_link_libraries(tether_cli PRIVATE tether::core CLI11::CLI11 nlohmann_json::nlohmann_json)
set_property(SOURCE tether/main.cpp APPEND PROPERTY COMPILE_DEFINITIONS  # only where used: see core/
  TETHER_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  TETHER_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_PREFIX}/${TETHER_CONFIG_INSTALL_DIR}")
install(TARGETS tether_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_subdirectory(reports)
