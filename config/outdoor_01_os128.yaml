# outdoor_01 with a spinning sensor: the simulated Ouster OS1-128 (128 x 1024 at 10 Hz, ~95k points
# a frame) in place of the MID-360, deskewed, started from the first ground-truth pose.
# The voxel leaf is 0.6 m (about 10k points a frame) for speed: 23 ms a frame against 51 ms at
# 0.25 m (30k points), at the same accuracy over the first 25 s (ATE 0.006 / 0.007 m). At 0.25 m
# and registration weight 1.0 the estimate oscillated vertically (0.13 m in 4 s); the estimator's
# default weight of 0.3 keeps the IMU in the loop and removed that.
source:
  module: sim
  scenario: outdoor_01
  set: ["sensor.type=os128"]
preprocess:
  - { module: deskew }                         # IMU motion compensation of the 0.1 s sweep
  - { module: crop, min_range: 0.5, max_range: 60.0 }
  - { module: voxel_grid, leaf: 0.6 }
registration:
  module: vgicp
  resolution: 1.0
  k_neighbors: 10
estimator:
  mode: tight
  window: 5.0
  scan_to_scan: 3
init:
  from_reference: true
sinks:
  - { module: trajectory, path: trajectory.tum }
