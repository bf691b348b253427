# indoor_easy started without a pose: global localization by global/scan_context (Scan Context
# place recognition, 4-DoF) after a 10 s gravity window, instead of indoor_easy.yaml's ground-truth start.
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
  from_reference: false
  # The Kinect's narrow view needs 10 s of odometry before a room tells itself from the others,
  # and its dense map a sharp surface test for the margin.
  gravity_window: 10.0
  scan_span: 10.0
  relocalize_span: 20.0       # re-localization: 20 s of frames merged (rooms here repeat)
  surface_distance: 0.03
global:                       # places every 0.5 m, the Kinect's 5.5 m, the 3 m ceiling left out
  module: scan_context
  max_radius: 6.0
  rings: 12
  place_spacing: 0.5
  sensor_height: 1.25
  max_height: 2.4
sinks:
  - { module: trajectory, path: trajectory.tum }
