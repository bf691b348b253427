tether_add_benchmark(bench_deskew SOURCES bench_deskew.cpp)
if(TARGET bench_deskew)
  target_include_directories(bench_deskew PRIVATE ${PROJECT_SOURCE_DIR}/tests/deskew)
  add_dependencies(bench_deskew tether_preprocess_deskew)
endif()

# Evidence tools (not run by CTest): the simulator's distortion over whole intervals.
if(TARGET tether_sim_internal AND TETHER_BUILD_BENCHMARKS)
  add_executable(deskew_sim_report sim_report.cpp)
  tether_target_options(deskew_sim_report)
  target_include_directories(deskew_sim_report PRIVATE ${PROJECT_SOURCE_DIR}/tests/deskew)
  target_link_libraries(deskew_sim_report PRIVATE tether::core tether_sim_internal)
  target_compile_definitions(deskew_sim_report PRIVATE TETHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(deskew_sim_report tether_preprocess_deskew)
endif()

