# config/indoor_easy.yaml recorded for the Foxglove app (README: Deploy, Recording a run for
# Foxglove): the simulator's indoor_easy scenario (a calm hand-held walk with a depth camera through
# the hall and two rooms, all mapped), started from the first ground-truth pose. sink/mcap writes
# what sink/foxglove would show live to run.mcap in the output folder, beside summary.json:
#   build/bin/tether run config/indoor_easy_mcap.yaml --out out/mcap
# then open out/mcap/run.mcap in the Foxglove app and load config/foxglove_layout.json.
source:
  module: sim
  scenario: indoor_easy
preprocess:
  - { module: crop, min_range: 0.3, max_range: 6.0 }
  - { module: voxel_grid, leaf: 0.08 }
registration:
  module: vgicp
  resolution: 0.25           # 0.3 m voxels can hold both faces of a 0.2 m wall: a pose bias of ~0.14 m
  k_neighbors: 10
estimator:
  mode: tight
  window: 5.0
  scan_to_scan: 3
  imu:                       # the scenario's Kinect IMU (LSM6DSM at twice its datasheet noise)
    acc_noise: 0.00177
    gyro_noise: 0.000133
    acc_bias_random_walk: 0.0002
    gyro_bias_random_walk: 0.00001
init:
  from_reference: true
  # Used by a global start instead (--set init.from_reference=false): the Kinect's narrow view
  # needs 10 s of odometry before a room tells itself from the others, and its dense map a sharp
  # surface test for the margin.
  gravity_window: 10.0
  scan_span: 10.0
  relocalize_span: 20.0       # re-localization: 20 s of frames merged (rooms here repeat)
  surface_distance: 0.03
global: { module: bbs4d, max_points: 500 }   # 500 of the ~1400 scan voxels: a third of the search, same pose
sinks:
  - { module: trajectory, path: trajectory.tum }
  - { module: mcap, path: run.mcap }          # zstd chunks; compression: lz4 | none
