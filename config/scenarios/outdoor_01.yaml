# outdoor_01: the paper's Outdoor01 sequence, simulated. A hand-held Livox MID-360 walks the
# 280 x 200 m campus on its road grid and meets the four challenge regions of the paper:
#   A) quick translation and rotation (~1.6 m/s, ~1.1 rad/s)
#   B) the view fully occluded several times (blackouts: scans with no points)
#   C) violent shaking in random directions (~5 rad/s for 8 s)
#   D) ~190 m through unmapped space east of the map (the map is cropped at x = 280), and back
# The intervals of A-C are below; D is found from the map crop and written as "unmapped".
name: outdoor_01
description: "campus, MID-360, regions A-D (quick motion, blackouts, shaking, 190 m unmapped)"
seed: 1
world:
  type: campus
  layout_seed: 7                 # the same campus for outdoor_01 and outdoor_02
sensor:
  type: mid360
  # MID-360's built-in IMU sits a few cm from the optical centre; the head is slightly tilted.
  T_imu_lidar: { xyz: [-0.011, -0.0234, 0.044], rpy_deg: [0.6, -1.2, 0.9] }
imu:
  rate: 200
  acc_noise: 0.02                # m/s^2/sqrt(Hz)
  gyro_noise: 0.002              # rad/s/sqrt(Hz)
  acc_bias_rw: 0.0005            # m/s^3/sqrt(Hz)
  gyro_bias_rw: 0.00002          # rad/s^2/sqrt(Hz)
  acc_bias: [0.05, -0.04, 0.03]
  gyro_bias: [0.003, -0.002, 0.0015]
  acc_range: 39.2                # +-4 g
  gyro_range: 34.9               # +-2000 deg/s
map:
  spacing: 0.25
  noise: 0.02
  keep: { min: [0, 0], max: [280, 200] }
  missing_objects: 2             # in the world, not in the map
  phantom_objects: 2             # in the map, not in the world
trajectory:
  start: [20, 10, 0]
  height: 1.3
  speed: 1.5
  turn_rate: 0.8
  idle_start: 5
  idle_end: 3
  waypoints:
    - [90, 10]
    - [90, 100]                  # A on this leg
    - [170, 100]                 # B on this leg
    - [250, 100]                 # C on this leg
    - [330, 100]                 # leaves the map at x = 280
    - [330, 190]
    - [250, 190]                 # back on the map at x = 280
    - [200, 190]
challenges:
  - { type: quick_motion, start: 62, end: 92, label: "A_quick_motion", speed: 1.6, turn_rate: 1.1 }
  - { type: blackout, start: 124, end: 127, label: "B_blackout" }
  - { type: blackout, start: 137, end: 139, label: "B_blackout" }
  - { type: blackout, start: 150, end: 154, label: "B_blackout" }
  - { type: shaking, start: 185, end: 193, label: "C_shaking", rate: 5.0 }
