# The corridor of the registration conformance suite serves the registration factor's tests too.
tether_add_test(window_test SOURCES registration_factor_test.cpp marginalization_test.cpp estimator_test.cpp global_init_test.cpp
  lost_test.cpp session_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/registration/conformance/test_scenes.cpp TIMEOUT 900)
target_include_directories(window_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/registration/conformance)

# Whole scenarios (the demo's first minute, a kidnapping): labelled integration.
tether_add_test(scenario_test SOURCES demo_test.cpp LABELS integration TIMEOUT 900)
