# The sliding window's parts: the registration factor (on the corridor of the registration
# conformance suite and the small_gicp pair), marginalization, the estimator on a short scene,
# re-localization's evidence over attempts.
tether_add_test(window_test
  SOURCES registration_factor_test.cpp marginalization_test.cpp estimator_test.cpp place_tracks_test.cpp
    ${PROJECT_SOURCE_DIR}/tests/registration/conformance/test_scenes.cpp
  LABELS unit
  TIMEOUT 900)
target_include_directories(window_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/registration/conformance)
# The run summary's bounded record of per-frame times (core/src, not an installed header).
tether_add_test(timing_samples_test SOURCES timing_samples_test.cpp ${PROJECT_SOURCE_DIR}/core/src/timing_samples.cpp
  LABELS unit)
target_include_directories(timing_samples_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src)

# The whole pipeline on simulated scenes: the global start, lost detection and re-localization,
# the session API.
tether_add_test(window_pipeline_test
  SOURCES global_init_test.cpp lost_test.cpp session_test.cpp
  LABELS integration
  TIMEOUT 900)

# Whole scenarios (the demo's first minute, a kidnapping).
tether_add_test(scenario_test SOURCES demo_test.cpp LABELS integration TIMEOUT 900)

# Live semantics of the session: a silent lidar (no_scans), stamps that jump back (a reset); on
# hand-made streams without an estimator, and on a simulated scene with one (the whole pipeline).
tether_add_test(session_live_faults_test SOURCES live_faults_test.cpp LABELS unit)
tether_add_test(session_live_test SOURCES live_session_test.cpp LABELS integration TIMEOUT 900)
