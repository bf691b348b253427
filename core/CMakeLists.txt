configure_file(include/tether/version.hpp.in "${PROJECT_BINARY_DIR}/include/tether/version.hpp" @ONLY)

# Three libraries (DESIGN.md, "Layout"):
#   tether_sdk         tether::sdk         what every module compiles against and links: the module
#                                          interfaces and their support, tether/*.hpp and src/sdk/.
#                                          Eigen and spdlog are public; yaml-cpp stays inside.
#   tether_factor_sdk  tether::factor_sdk  tether::sdk plus Ceres (public) for factor plugins: the
#                                          pose block layout and the SE(3) manifold, tether/factor/
#                                          and src/factor/.
#   tether_core        tether::core        the engine (estimator, session, host, pipeline, map cache,
#                                          run, evaluation), engine/include/tether/engine/ and the
#                                          rest of src/.
#                                          Front ends and tests link it; no module does.
set(tether_public_includes
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

file(GLOB sdk_sources CONFIGURE_DEPENDS src/sdk/*.cpp)
add_library(tether_sdk SHARED ${sdk_sources})
add_library(tether::sdk ALIAS tether_sdk)
tether_target_options(tether_sdk)
set_target_properties(tether_sdk PROPERTIES OUTPUT_NAME tether_sdk EXPORT_NAME sdk
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(tether_sdk PUBLIC ${tether_public_includes})
target_link_libraries(tether_sdk PUBLIC Eigen3::Eigen spdlog::spdlog PRIVATE yaml-cpp)

file(GLOB factor_sdk_sources CONFIGURE_DEPENDS src/factor/*.cpp)
add_library(tether_factor_sdk SHARED ${factor_sdk_sources})
add_library(tether::factor_sdk ALIAS tether_factor_sdk)
tether_target_options(tether_factor_sdk)
set_target_properties(tether_factor_sdk PROPERTIES OUTPUT_NAME tether_factor_sdk EXPORT_NAME factor_sdk
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_link_libraries(tether_factor_sdk PUBLIC tether_sdk Ceres::ceres)

# The evaluation (APE/RPE, corruptions, integrity, the plots): its own library, the one place
# that draws (Cairo). Its objects are part of libtether_core, whose run summary uses them and
# which exports tether/engine/eval.hpp to the CLI.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo cairo-svg cairo-pdf cairo-png)
file(GLOB eval_sources CONFIGURE_DEPENDS src/eval/*.cpp)
add_library(tether_eval OBJECT ${eval_sources})
tether_target_options(tether_eval)
set_target_properties(tether_eval PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(tether_eval PRIVATE tether_sdk PkgConfig::CAIRO)
target_include_directories(tether_eval PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/engine/include")

# The engine: src/*.cpp and one folder level below (src/estimator/, src/engine/, ...), without
# the SDKs' and the evaluation's folders.
file(GLOB core_sources CONFIGURE_DEPENDS src/*.cpp src/*/*.cpp)
list(FILTER core_sources EXCLUDE REGEX "/src/(eval|sdk|factor)/")
add_library(tether_core SHARED ${core_sources} $<TARGET_OBJECTS:tether_eval>)
add_library(tether::core ALIAS tether_core)
tether_target_options(tether_core)
set_target_properties(tether_core PROPERTIES OUTPUT_NAME tether_core EXPORT_NAME core
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
# The engine's headers have an include root of their own (engine/include/tether/engine/), so that
# a module, which sees only the SDK's root, cannot include one even in the build tree.
target_include_directories(tether_core PUBLIC ${tether_public_includes}
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/engine/include>)
# Public: the SDKs, which the engine headers include (the estimator's factors are Ceres types).
# yaml-cpp (and PCL) stay private.
target_link_libraries(tether_core
  PUBLIC tether_sdk tether_factor_sdk
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json PkgConfig::CAIRO ${CMAKE_DL_LIBS} Threads::Threads)

file(RELATIVE_PATH module_dir_from_bin "/prefix/${CMAKE_INSTALL_BINDIR}" "/prefix/${TETHER_MODULE_INSTALL_DIR}")
# On the one file that needs them: a build folder's path in every file's flags would make each
# clone's build miss the compiler cache (CMakeLists.txt: TETHER_CCACHE).
set_property(SOURCE src/host.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  TETHER_MODULE_DIR_FROM_BIN="${module_dir_from_bin}"
  TETHER_INSTALL_MODULE_DIR="${CMAKE_INSTALL_PREFIX}/${TETHER_MODULE_INSTALL_DIR}"
  TETHER_BUILD_MODULE_DIR="${TETHER_MODULE_BUILD_DIR}")

install(TARGETS tether_sdk tether_factor_sdk tether_core EXPORT tetherTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/tether DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
install(DIRECTORY engine/include/tether DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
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
