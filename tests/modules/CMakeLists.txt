tether_add_test(modules_test SOURCES dataset_source_test.cpp preprocess_test.cpp trajectory_sink_test.cpp jsonl_sink_test.cpp
                LIBRARIES nlohmann_json::nlohmann_json LABELS unit data)
