source:
  module: dataset
  path: ../ouster_os1_128_small    # a subsampled copy of ../shared/data/sequences/ouster_os1_128
  scans: "frame_*.pcd"
  imu_columns: [1, 3, 4, 5, 6, 7, 8]
  imu_stamp_unit: ns
  acc_unit: g
  gyro_unit: deg/s
extrinsics:
  T_imu_lidar: [0.0, 0.0, 0.03618, 0.0, 0.0, 3.14159265358979]
preprocess:
  - { module: crop, min_range: 1.0, max_range: 80.0 }
  - { module: crop, name: body_filter, box: remove_inside, box_min: [-0.5, -0.5, -0.5], box_max: [0.5, 0.5, 0.5] }
  - { module: voxel_grid, leaf: 0.25 }
sinks:
  - { module: trajectory, path: out.tum, format: tum }
run:
  threads: 2
