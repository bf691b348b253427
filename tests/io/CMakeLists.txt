tether_add_test(io_test SOURCES io_test.cpp recorded_topics_test.cpp point_fields_test.cpp live_queue_test.cpp LABELS unit data)
