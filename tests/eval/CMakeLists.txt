# Evaluation: evo's published KITTI 00 figures, unit tests, the plot, and the `tether eval` CLI.
tether_add_test(eval_evo_test SOURCES eval_evo_test.cpp LABELS unit data)
tether_add_test(eval_unit_test SOURCES eval_unit_test.cpp integrity_test.cpp consistency_test.cpp LABELS unit)

# The plot test reaches the internal figure header and reads the PNG back with Cairo.
tether_add_test(eval_plot_test SOURCES eval_plot_test.cpp LIBRARIES PkgConfig::CAIRO LABELS unit)
target_include_directories(eval_plot_test PRIVATE "${PROJECT_SOURCE_DIR}/core/src/eval")

tether_add_test(eval_cli_test SOURCES eval_cli_test.cpp LIBRARIES nlohmann_json::nlohmann_json LABELS unit data)
add_dependencies(eval_cli_test tether_cli)
