# The example factor plugin (plugins/position_prior): its residuals, and the pipeline with it.
tether_add_test(plugins_test SOURCES position_prior_test.cpp LIBRARIES tether::testing LABELS integration TIMEOUT 900)
if(TARGET plugins_test)
  add_dependencies(plugins_test tether_factor_position_prior tether_source_sim tether_registration_vgicp
                   tether_preprocess_crop tether_preprocess_voxel_grid)
endif()
