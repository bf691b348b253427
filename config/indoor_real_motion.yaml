# Localization in the simulator's indoor_real_motion scenario: a real hand-held trajectory and the
# IMU recorded with it (../shared/data/imu/real_imu_with_trajectory, 80 s), with Kinect scans
# ray-cast in the indoor floor. The IMU is real, its noise not known: the estimator's default
# (conservative) IMU figures.
source:
  module: sim
  scenario: indoor_real_motion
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
