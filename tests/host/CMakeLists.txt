# Test libraries for the host: one good module and deliberately broken ones. They live in their
# own folder so that they never show up on the normal module search path.
set(test_module_dir "${CMAKE_CURRENT_BINARY_DIR}/test_modules")
set(test_libs good_preprocessor bad_abi bad_eigen_version bad_eigen_align bad_kind no_entry throwing_create
    unresolved_symbol)
set(test_lib_names preprocess_counting preprocess_bad_abi preprocess_bad_eigen_version preprocess_bad_eigen_align
    preprocess_bad_kind preprocess_no_entry preprocess_throwing preprocess_unresolved)
foreach(src name IN ZIP_LISTS test_libs test_lib_names)
  add_library(test_${src} MODULE libs/${src}.cpp)
  target_link_libraries(test_${src} PRIVATE tether::sdk)  # as a module: the SDK only
  target_compile_features(test_${src} PRIVATE cxx_std_17)
  set_target_properties(test_${src} PROPERTIES PREFIX "lib" OUTPUT_NAME "tether_${name}"
    LIBRARY_OUTPUT_DIRECTORY "${test_module_dir}" CXX_VISIBILITY_PRESET hidden)
  if(TETHER_SANITIZE)
    target_compile_options(test_${src} PRIVATE -fsanitize=address,undefined)
    target_link_options(test_${src} PRIVATE -fsanitize=address,undefined)
  endif()
  if(TETHER_TSAN)
    target_compile_options(test_${src} PRIVATE -fsanitize=thread)
    target_link_options(test_${src} PRIVATE -fsanitize=thread)
  endif()
  list(APPEND test_lib_targets test_${src})
endforeach()
# Not a shared library at all, and an empty file.
file(WRITE "${test_module_dir}/libtether_preprocess_text.so" "this is a text file, not an ELF object\n")
file(WRITE "${test_module_dir}/libtether_preprocess_empty.so" "")

tether_add_test(host_test SOURCES host_test.cpp LABELS unit)
target_compile_definitions(host_test PRIVATE TETHER_TEST_MODULE_DIR="${test_module_dir}")
add_dependencies(host_test ${test_lib_targets})
