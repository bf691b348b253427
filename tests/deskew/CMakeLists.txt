# preprocess/deskew: synthetic sweeps with a known trajectory, the edges, and the simulator.
tether_add_test(deskew_test SOURCES deskew_test.cpp)
add_dependencies(deskew_test tether_preprocess_deskew)
