tether_add_test(config_test SOURCES config_test.cpp pipeline_check_test.cpp settings_table_test.cpp LABELS unit)
