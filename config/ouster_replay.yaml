# The demo pipeline that `tether run` runs with no arguments.
#
# Until the estimator lands, the demo replays the real Ouster OS1-128 frames in
# ../shared/data and runs them through the preprocessing chain; it reports what it read, how
# long each stage took, and writes summary.json. (It becomes the simulator's indoor_hard
# localization demo when the estimator issue lands.)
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
