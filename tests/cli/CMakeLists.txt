tether_add_test(cli_test SOURCES cli_test.cpp LIBRARIES nlohmann_json::nlohmann_json LABELS integration)
add_dependencies(cli_test tether_cli)
