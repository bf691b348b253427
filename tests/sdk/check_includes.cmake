# cmake -DSOURCE_DIR=<tether> -P check_includes.cmake (tests/sdk/CMakeLists.txt): what each side
# of the SDK boundary may include.
#   core/include/tether/*.hpp, core/src/sdk/   no engine, factor SDK, Ceres, yaml-cpp or PCL header
#                                              (yaml-cpp only inside core/src/sdk/config.cpp)
#   core/include/tether/factor/, core/src/factor/  no engine, yaml-cpp or PCL header
#   modules/, plugins/                         no engine header (their tests excepted)
#   tether/engine/, tether/testing/ (installed)  no yaml-cpp or PCL header either
set(problems "")
function(check_files files forbidden)
  foreach(file IN LISTS files)
    file(STRINGS "${file}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
    foreach(line IN LISTS lines)
      if(line MATCHES "${forbidden}")
        file(RELATIVE_PATH rel "${SOURCE_DIR}" "${file}")
        string(STRIP "${line}" line)
        set(problems "${problems}\n  ${rel}: ${line}" PARENT_SCOPE)
      endif()
    endforeach()
  endforeach()
endfunction()

file(GLOB sdk_files "${SOURCE_DIR}/core/include/tether/*.hpp" "${SOURCE_DIR}/core/src/sdk/*")
list(FILTER sdk_files EXCLUDE REGEX "/core/src/sdk/config\\.cpp$")
check_files("${sdk_files}" "[<\"](tether/engine/|tether/factor/|ceres/|yaml-cpp/|pcl/)")
file(GLOB sdk_config "${SOURCE_DIR}/core/src/sdk/config.cpp")
check_files("${sdk_config}" "[<\"](tether/engine/|tether/factor/|ceres/|pcl/)")
file(GLOB factor_files "${SOURCE_DIR}/core/include/tether/factor/*.hpp" "${SOURCE_DIR}/core/src/factor/*")
check_files("${factor_files}" "[<\"](tether/engine/|yaml-cpp/|pcl/)")
file(GLOB_RECURSE module_files "${SOURCE_DIR}/modules/*.cpp" "${SOURCE_DIR}/modules/*.hpp" "${SOURCE_DIR}/modules/*.h"
  "${SOURCE_DIR}/plugins/*.cpp" "${SOURCE_DIR}/plugins/*.hpp" "${SOURCE_DIR}/plugins/*.h")
list(FILTER module_files EXCLUDE REGEX "_test\\.cpp$")
check_files("${module_files}" "[<\"]tether/engine/")
file(GLOB_RECURSE installed_engine_headers "${SOURCE_DIR}/core/engine/include/tether/engine/*.hpp"
  "${SOURCE_DIR}/tests/testing/include/*.hpp")
check_files("${installed_engine_headers}" "[<\"](yaml-cpp/|pcl/)")

if(problems)
  message(FATAL_ERROR "includes across the SDK boundary (DESIGN.md, \"Layout\"):${problems}")
endif()
message(STATUS "sdk includes: ok")
