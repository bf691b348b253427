# Replays the real Ouster OS1-128 frames of ../shared/data through the preprocessing chain
# (no registration section, so no estimator): what was read and how long each stage took.
source:
  module: dataset
  path: ../../shared/data/sequences/ouster_os1_128
  scans: "frame_*.pcd"
  first_stamp: 991.587364520     # the frames' sensor time (see the PCD header comment)
  imu: imu.csv
  imu_columns: [1, 3, 4, 5, 6, 7, 8]
  imu_stamp_unit: ns
  acc_unit: g
  gyro_unit: deg/s
preprocess:
  - { module: crop, min_range: 1.0, max_range: 80.0 }
  - { module: voxel_grid, leaf: 0.25 }
sinks:
  - { module: trajectory, path: trajectory.tum }
run:
  threads: 2
