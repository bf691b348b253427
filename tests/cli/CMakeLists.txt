tether_add_test(cli_test SOURCES cli_test.cpp LIBRARIES nlohmann_json::nlohmann_json LABELS integration)
add_dependencies(cli_test tether_cli)
# The bad-input matrix (README: "What tether refuses"): every case through the CLI.
tether_add_test(cli_bad_input_test SOURCES bad_input_test.cpp LABELS unit)
add_dependencies(cli_bad_input_test tether_cli tether_source_dataset tether_preprocess_voxel_grid tether_sink_trajectory
                 tether_registration_ndt)
# The README's module table against the modules in the tree.
tether_add_test(readme_modules_test SOURCES readme_modules_test.cpp LABELS unit)
