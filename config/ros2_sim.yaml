# The simulator's indoor_easy walk, localized and published as ROS 2 topics over DDS (sink/ros2,
# Cyclone DDS; no ROS 2 installation needed): `tether run config/ros2_sim.yaml`, then on a ROS 2
# machine on the same network and ROS_DOMAIN_ID: `ros2 topic echo /odom`, or RViz 2 with the
# fixed frame `map` (a subscriber that comes late still gets the last 100 messages: transient
# local; `wait_for_subscribers: 1` would hold the first frame until every topic has one).
source: { module: sim, scenario: indoor_easy }
preprocess:
  - { module: crop, min_range: 0.3, max_range: 6.0 }
  - { module: voxel_grid, leaf: 0.08 }
registration: { module: vgicp, resolution: 0.25 }
estimator: { mode: tight, window: 5.0 }
init: { from_reference: true }
sinks:
  - module: ros2
    odometry_topic: /odom
    pose_topic: /pose
    map_frame: map
    base_frame: base_link
    durability: transient_local
    depth: 100
  - { module: trajectory, path: trajectory.tum }
