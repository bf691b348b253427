# `cmake --install` into a temporary prefix; the installed binary, modules, config and CMake
# package are checked, and an out-of-tree module is built against them.
if(NOT TETHER_SANITIZE AND NOT TETHER_TSAN)  # the installed, unsanitized layout is what users get
  add_test(NAME install.prefix_and_external_module
    COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh" "${PROJECT_BINARY_DIR}" "${PROJECT_SOURCE_DIR}")
  set_tests_properties(install.prefix_and_external_module PROPERTIES TIMEOUT 600 LABELS integration)
endif()
