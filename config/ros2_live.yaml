# The daemon on a robot with ROS 2 (Humble, Jazzy), through DDS without a ROS 2 installation:
# live PointCloud2 and Imu in, poses with covariance, TF and diagnostics out, as ROS 2 topics.
# Start it with `ROS_DOMAIN_ID=<the robot's> tether run config/ros2_live.yaml` (Ctrl-C or SIGTERM
# stops it cleanly; CYCLONEDDS_URI picks the network interface as it does for ROS 2). Adapt the
# topics, the map and the frames; the extrinsic comes from the robot's /tf_static (its IMU's frame
# to the clouds'), else from `extrinsics.T_imu_lidar` below.
source:
  module: ros2
  points_topic: /points
  imu_topic: /imu
  sensor_qos: best_effort   # ROS 2's sensor data profile: matches reliable and best-effort drivers
  extrinsic_wait: 10.0      # s the start waits for the first messages and /tf_static
preprocess:
  - { module: deskew }
  - { module: crop, min_range: 0.5, max_range: 60.0 }
  - { module: voxel_grid, leaf: 0.25 }
registration: { module: vgicp, resolution: 1.0 }
estimator: { mode: tight, window: 5.0 }
map: { path: /var/lib/tether/map.pcd }
global: { module: bbs2d }  # no initial pose: found on the map (or give init.pose, or /initialpose)
# extrinsics: { T_imu_lidar: [0, 0, 0, 0, 0, 0, 1] }
live: { scan_timeout: 1.0, backward_tolerance: 0.1 }
sinks:
  - module: ros2
    odometry_topic: /tether/odometry   # not /odom: that is the robot's own odometry, usually
    pose_topic: /tether/pose
    map_frame: map
    base_frame: base_link
    odom_frame: odom          # map -> odom, composed with the robot's odom -> base_link on /tf
    base_in_imu: [0, 0, 0, 0, 0, 0, 1]
  - { module: trajectory, path: trajectory.tum }
