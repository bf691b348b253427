# Every kind of problem at once: `tether check` must report all of them, in order.
source:
  module: dataset
  scans: "*.pcd"
  acc_unit: gee
preprocess:
  - module: crop
    max_rang: 30.0
  - module: voxel_grid
    leaf: tiny
  - module: voxel_grid
    leaf: 500.0
  - module: voxelgrid
  - module: trajectory
sinks:
  - module: trajectory
    format: tum
    fsync: maybe
extrinsics:
  T_imu_lidar: [1, 2, 3]
map:
  path: does_not_exist.pcd
sinkz: []
