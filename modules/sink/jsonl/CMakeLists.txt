tether_add_module(sink jsonl SOURCES jsonl_sink.cpp LIBRARIES nlohmann_json::nlohmann_json)
