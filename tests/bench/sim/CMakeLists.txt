# Generation speed of the simulator per shipped scenario (measured, never asserted).
tether_add_benchmark(sim_bench SOURCES sim_bench.cpp LIBRARIES tether_sim_internal)
