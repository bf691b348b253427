# preprocess/deskew: synthetic sweeps with a known trajectory, the edges, and the simulator.
tether_add_test(deskew_test SOURCES deskew_test.cpp LABELS unit)
add_dependencies(deskew_test tether_preprocess_deskew)

# The simulator's internals give the true trajectory and surfaces.
tether_add_test(deskew_sim_test SOURCES sim_deskew_test.cpp LIBRARIES tether_sim_internal LABELS unit)
add_dependencies(deskew_sim_test tether_preprocess_deskew)
