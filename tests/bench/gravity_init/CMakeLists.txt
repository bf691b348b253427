# The whole gravity initialization (2 s window of odometry + the batch problem) on simulated scans.
tether_add_benchmark(bench_gravity_init SOURCES bench_gravity_init.cpp LIBRARIES tether_sim_internal)
if(TARGET bench_gravity_init)
  add_dependencies(bench_gravity_init tether_registration_vgicp tether_preprocess_crop tether_preprocess_voxel_grid)
endif()
