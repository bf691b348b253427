# Localization in the simulator's outdoor_02 scenario: a hand-held MID-360 on a campus, with
# quick motion, blackouts, shaking, 280 m through unmapped space and map defects (see
# config/scenarios/outdoor_02.yaml), started from the first ground-truth pose.
source:
  module: sim
  scenario: outdoor_02
preprocess:
  - { module: deskew }                         # IMU motion compensation of the 0.1 s sweep
  - { module: crop, min_range: 0.5, max_range: 60.0 }
  - { module: voxel_grid, leaf: 0.25 }
registration:
  module: vgicp
  resolution: 1.0
  k_neighbors: 10
estimator:
  mode: tight
  window: 5.0
  scan_to_scan: 3
  # Integrity: a 360 deg LiDAR's odometry off the map drifts far less than the Kinect's (here about
  # 0.1 % of the distance; 0.3 % keeps a margin of 3): lost after ~230 m off the map, not 35 m.
  integrity_drift: 0.003
init:
  from_reference: true
global: { module: bbs2d }                      # re-localization, should tracking be lost
sinks:
  - { module: trajectory, path: trajectory.tum }
