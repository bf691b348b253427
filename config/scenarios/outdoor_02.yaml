# outdoor_02: the paper's Outdoor02 sequence, simulated: the same campus and sensor as outdoor_01
# on another route, with the regions A-D in another order of places and a longer unmapped stretch:
#   A) quick translation and rotation (~1.6 m/s, ~1.1 rad/s)
#   B) blackouts (scans with no points), four of them
#   C) violent shaking in random directions (~5 rad/s for 10 s)
#   D) ~280 m through unmapped space east of the map (cropped at x = 280), and back
# The map also has defects: objects that the world no longer has, and the reverse.
name: outdoor_02
description: "campus, MID-360, regions A-D (quick motion, blackouts, shaking, 280 m unmapped), map defects"
seed: 2
world:
  type: campus
  layout_seed: 7
sensor:
  type: mid360
  T_imu_lidar: { xyz: [-0.011, -0.0234, 0.044], rpy_deg: [0.6, -1.2, 0.9] }
imu:
  rate: 200
  acc_noise: 0.02
  gyro_noise: 0.002
  acc_bias_rw: 0.0005
  gyro_bias_rw: 0.00002
  acc_bias: [-0.03, 0.05, -0.04]
  gyro_bias: [-0.002, 0.0025, -0.001]
  acc_range: 39.2
  gyro_range: 34.9
map:
  spacing: 0.25
  noise: 0.02
  keep: { min: [0, 0], max: [280, 200] }
  missing_objects: 4
  phantom_objects: 4
trajectory:
  start: [250, 100, 180]
  height: 1.3
  speed: 1.5
  turn_rate: 0.8
  idle_start: 5
  idle_end: 3
  waypoints:
    - [170, 100]                 # A on this leg
    - [170, 10]                  # B on this leg
    - [250, 10]                  # C on this leg
    - [330, 10]                  # leaves the map at x = 280
    - [330, 190]
    - [250, 190]                 # back on the map at x = 280
    - [250, 150]
challenges:
  - { type: quick_motion, start: 15, end: 45, label: "A_quick_motion", speed: 1.6, turn_rate: 1.1 }
  - { type: blackout, start: 65, end: 68, label: "B_blackout" }
  - { type: blackout, start: 75, end: 77, label: "B_blackout" }
  - { type: blackout, start: 86, end: 89, label: "B_blackout" }
  - { type: blackout, start: 97, end: 101, label: "B_blackout" }
  - { type: shaking, start: 125, end: 135, label: "C_shaking", rate: 5.0 }
