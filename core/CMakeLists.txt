configure_file(include/tether/version.hpp.in "${PROJECT_BINARY_DIR}/include/tether/version.hpp" @ONLY)

# The evaluation (APE/RPE, corruptions, integrity, the plots): its own library, the one place
# that draws (Cairo). Its objects are part of libtether_core, whose run summary uses them and
# which exports tether/engine/eval.hpp to the CLI.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo cairo-svg cairo-pdf cairo-png)
file(GLOB eval_sources CONFIGURE_DEPENDS src/eval/*.cpp)
add_library(tether_eval OBJECT ${eval_sources})
tether_target_options(tether_eval)
set_target_properties(tether_eval PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(tether_eval PRIVATE include "${PROJECT_BINARY_DIR}/include")
target_link_libraries(tether_eval PRIVATE Eigen3::Eigen spdlog::spdlog PkgConfig::CAIRO)

# Sources: src/*.cpp and one folder level below (src/estimator/, src/engine/, ...).
file(GLOB core_sources CONFIGURE_DEPENDS src/*.cpp src/*/*.cpp)
list(FILTER core_sources EXCLUDE REGEX "/src/eval/")
add_library(tether_core SHARED ${core_sources} $<TARGET_OBJECTS:tether_eval>)
add_library(tether::core ALIAS tether_core)
tether_target_options(tether_core)
set_target_properties(tether_core PROPERTIES OUTPUT_NAME tether_core EXPORT_NAME core
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(tether_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Public: what the SDK headers include (factor plugins build Ceres cost functions). yaml-cpp
# (and PCL) stay private.
target_link_libraries(tether_core
  PUBLIC Eigen3::Eigen spdlog::spdlog Ceres::ceres
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json PkgConfig::CAIRO ${CMAKE_DL_LIBS} Threads::Threads)

file(RELATIVE_PATH module_dir_from_bin "/prefix/${CMAKE_INSTALL_BINDIR}" "/prefix/${TETHER_MODULE_INSTALL_DIR}")
# On the one file that needs them: a build folder's path in every file's flags would make each
# clone's build miss the compiler cache (CMakeLists.txt: TETHER_CCACHE).
set_property(SOURCE src/host.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  TETHER_MODULE_DIR_FROM_BIN="${module_dir_from_bin}"
  TETHER_INSTALL_MODULE_DIR="${CMAKE_INSTALL_PREFIX}/${TETHER_MODULE_INSTALL_DIR}"
  TETHER_BUILD_MODULE_DIR="${TETHER_MODULE_BUILD_DIR}")

install(TARGETS tether_core EXPORT tetherTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/tether DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
install(FILES "${PROJECT_BINARY_DIR}/include/tether/version.hpp" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tether)

include(CMakePackageConfigHelpers)
install(EXPORT tetherTargets NAMESPACE tether:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tether)
configure_package_config_file("${PROJECT_SOURCE_DIR}/tools/cmake/tetherConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/tetherConfig.cmake" INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tether)
write_basic_package_version_file("${PROJECT_BINARY_DIR}/tetherConfigVersion.cmake" COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/tetherConfig.cmake" "${PROJECT_BINARY_DIR}/tetherConfigVersion.cmake"
  "${PROJECT_SOURCE_DIR}/tools/cmake/TetherCompileOptions.cmake"
  "${PROJECT_SOURCE_DIR}/tools/cmake/TetherModule.cmake"
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tether)
