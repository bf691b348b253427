# The daemon on a robot with ROS 1: live PointCloud2 and Imu in, poses with covariance, TF and
# diagnostics out. Start it with `tether run config/ros1_live.yaml` (ROS_MASTER_URI from the
# environment; Ctrl-C or SIGTERM stops it cleanly). Adapt the topics, the map and the frames;
# the extrinsic comes from the robot's /tf_static (its IMU's frame to the clouds'), else from
# `extrinsics.T_imu_lidar` below.
source:
  module: ros1
  points_topic: /points
  imu_topic: /imu
  extrinsic_wait: 10.0      # s the start waits for the first messages and /tf_static
  relocalize_service: relocalize  # std_srvs/Trigger /tether/relocalize: re-localize on the whole map
preprocess:
  - { module: deskew }
  - { module: crop, min_range: 0.5, max_range: 60.0 }
  - { module: voxel_grid, leaf: 0.25 }
registration: { module: vgicp, resolution: 1.0 }
estimator: { mode: tight, window: 5.0 }
map: { path: /var/lib/tether/map.pcd }
global: { module: bbs2d }  # no initial pose: found on the map (or give init.pose)
# extrinsics: { T_imu_lidar: [0, 0, 0, 0, 0, 0, 1] }
# A lidar silent for scan_timeout s (IMU time) makes no_scans frames (diagnostics ERROR); a stamp
# that jumps back by more than backward_tolerance s (a bag looping, a driver restarted) resets.
live: { scan_timeout: 1.0, backward_tolerance: 0.1 }
sinks:
  - module: ros1
    map_frame: map
    base_frame: base_link
    odom_frame: odom          # map -> odom, composed with the robot's odom -> base_link
    base_in_imu: [0, 0, 0, 0, 0, 0, 1]
  - { module: trajectory, path: trajectory.tum }
