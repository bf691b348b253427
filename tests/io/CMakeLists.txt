tether_add_test(io_test SOURCES io_test.cpp LABELS unit data)
