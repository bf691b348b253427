# indoor_kidnap: the floor, Kinect, extrinsic and map of indoor_easy, with a kidnapping: a calm
# walk through the hall into room R1 (~40 s), then the whole rig goes dark for 3 s (no scans, no
# IMU: a blackout with imu: false, interval "kidnap") while it is carried through R1 and the door
# into room R2, more than 10 m in a straight line from where it went dark, and set down there;
# then ~40 s of calm walking through R2 and back into R1. What comes back after the dark has no
# motion prior: the estimator must notice that it is lost and re-localize on the map.
name: indoor_kidnap
description: "indoor floor, Azure Kinect, fair Kinect IMU: calm walk, 3 s dark (scans and IMU) carried 10+ m into the next room, calm walk"
seed: 13
world: indoor
sensor:
  type: kinect
  # Optical frame (z forward, x right, y down) to the IMU (x forward, z up), tilted 10 deg down.
  T_imu_lidar: { xyz: [0.05, -0.032, 0.002], rpy_deg: [-100, 0, -90] }
imu:
  # The Kinect's own IMU (LSM6DSM) at twice its datasheet noise densities.
  rate: 200
  acc_noise: 0.00177      # m/s^2/sqrt(Hz): 2 x 90 ug/sqrt(Hz)
  gyro_noise: 0.000133    # rad/s/sqrt(Hz): 2 x 3.8 mdps/sqrt(Hz)
  acc_bias_rw: 0.0002     # m/s^3/sqrt(Hz)
  gyro_bias_rw: 0.00001   # rad/s^2/sqrt(Hz)
  acc_bias: [0.04, -0.03, 0.05]
  gyro_bias: [0.002, -0.001, 0.0015]
map:
  spacing: 0.08
  noise: 0.005
trajectory:
  start: [3, 6.2, 0]
  height: 1.25
  speed: 0.7
  turn_rate: 0.6
  accel: 0.5
  idle_start: 5
  idle_end: 3
  waypoints:
    - [17.5, 6.2]                # the hall, eastwards between the furniture
    - [17.8, 4.4]
    - [20.6, 4.6]
    - { xy: [23.4, 4.6], wait: 1.5 }   # through the door into room R1; stands still, then dark
    # Carried while dark: fast, through R1 and the door into R2 (x = 31, y 6..7.2).
    - { xy: [29.6, 6.5], speed: 7.0, accel: 10.0, turn_rate: 3.0 }
    - { xy: [32.6, 6.6], speed: 7.0, accel: 10.0, turn_rate: 3.0 }
    - { xy: [34.0, 5.2], speed: 7.0, accel: 10.0, turn_rate: 3.0, wait: 0.6 }
    # Calm again: round R2 and back into R1.
    - [35.5, 8.8]
    - [39.0, 8.8]
    - [39.0, 4.0]
    - [35.6, 1.2]
    - [32.4, 4.8]
    - [32.4, 6.6]
    - [29.8, 6.6]                # back through the door into R1
challenges:
  # From the route's timing (--log-level debug): standing at the R1 door from 40.1 s, carried
  # from 41.6 s, set down at 44.2 s, 10.6 m from where it went dark.
  - { type: blackout, start: 41.4, end: 44.4, imu: false, label: kidnap }
