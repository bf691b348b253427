# indoor_hard: like the paper's Hard sequence: the same Kinect and floor as indoor_easy, with
#  - quick motion (~1.6 m/s, ~1.1 rad/s) through the hall,
#  - the 30 m featureless corridor (degenerate along its axis, interval "corridor"),
#  - complete degeneration: facing the corridor wall at 0.9 m and side-stepping along it for 8 s,
#    so that the sensor sees one plane only (interval "degeneration"; the paper's Hard sequence has
#    a short complete degeneration: indoor_blind keeps the 21.5 s this scenario had),
#  - an unmapped region: rooms N2 and N3 are cut out of the map (interval "unmapped", found from
#    the crop), entered from the east lobby and left into room N1.
name: indoor_hard
description: "indoor floor, Azure Kinect: quick motion, featureless corridor, facing a wall, unmapped rooms"
seed: 12
world: indoor
sensor:
  type: kinect
  T_imu_lidar: { xyz: [0.05, -0.032, 0.002], rpy_deg: [-100, 0, -90] }
imu:
  # The Azure Kinect's IMU (ST LSM6DSM) at twice its datasheet noise: accelerometer
  # 2 x 90 ug/sqrt(Hz) = 1.77e-3 m/s^2/sqrt(Hz), gyro 2 x 3.8 mdps/sqrt(Hz) = 1.33e-4 rad/s/sqrt(Hz).
  # The datasheet gives no bias random walk; these are those of Kinect calibrations
  # (Kalibr-style, consumer MEMS): 2e-4 m/s^3/sqrt(Hz) and 1e-5 rad/s^2/sqrt(Hz).
  rate: 200
  acc_noise: 0.00177
  gyro_noise: 0.000133
  acc_bias_rw: 0.0002
  gyro_bias_rw: 0.00001
  acc_bias: [-0.03, 0.04, -0.05]
  gyro_bias: [-0.0015, 0.002, -0.001]
map:
  spacing: 0.08
  noise: 0.005
  remove:
    - { min: [15.05, 12.11], max: [35.05, 25.2], label: "unmapped" }
trajectory:
  start: [3, 6.2, 0]
  height: 1.25
  speed: 0.7
  turn_rate: 0.7
  accel: 0.6
  idle_start: 5
  idle_end: 3
  waypoints:
    - [17.5, 6.2]                # quick motion along the hall...
    - [17.5, 9.2]
    - [3.0, 9.2]                 # ...and back
    - [2.8, 11.0]                # west lobby
    - [6.0, 11.0]                # into the corridor
    - { xy: [18.0, 11.0] }
    - { xy: [18.0, 11.0], yaw_deg: 90, wait: 2 }   # face the wall at 0.9 m
    - { xy: [20.4, 11.0], yaw_deg: 90, speed: 0.4 } # side-step along it (8 s facing the wall in all)
    - { xy: [20.4, 11.0], yaw_deg: 0, wait: 1 }
    - [34.0, 11.0]
    - [37.5, 11.2]               # east lobby
    - [37.5, 18.6]
    - [33.6, 18.6]               # through the door into N3 (unmapped)
    - [26.2, 15.6]
    - [23.6, 15.6]               # N2 (unmapped)
    - [16.4, 20.6]
    - [13.6, 20.6]               # N1 (mapped again)
    - [6.4, 17.6]
    - [3.6, 17.6]                # west lobby
    - [2.8, 11.5]
    - [2.8, 8.5]                 # back into the hall
    - [5.0, 6.2]
challenges:
  - { type: quick_motion, start: 6, end: 31, speed: 1.6, turn_rate: 1.1 }
  - { type: degeneration, start: 41.5, end: 96.5, label: "corridor" }
  - { type: degeneration, start: 60.8, end: 68.8, label: "degeneration" }   # facing the wall (yaw > 80 deg)
