# outdoor_01 with a spinning sensor: the simulated Ouster OS1-128 (128 x 1024 at 10 Hz, ~95k points
# a frame) in place of the MID-360, deskewed, started from the first ground-truth pose.
# The voxel leaf is 0.6 m (about 10k points a frame): registration factors sum over points, so
# with 30k points (leaf 0.25) they outweigh the IMU so far that deskewing with the estimated
# velocity and registering the deskewed scan then appear to feed back into a growing vertical oscillation
# (ATE 0.13 m in 4 s standing; 0.011 m at 0.6 m, 0.008 m at 0.25 m with registration.weight 0.2).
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
