# indoor_easy: like the paper's Easy01/Easy02: a hand-held Azure Kinect (75 x 65 deg, 0.5-5.5 m)
# walked at a calm pace through a small indoor space: the hall with furniture, two rooms, and
# back, about two minutes, no aggressive motion. The narrow field of view in a small, feature-poor
# space is what makes scan-to-scan odometry drift here; the whole floor is mapped.
name: indoor_easy
description: "indoor floor, Azure Kinect, calm hand-held walk through the hall and two rooms (~2 min)"
seed: 11
world: indoor
sensor:
  type: kinect
  # Optical frame (z forward, x right, y down) to the IMU (x forward, z up), tilted 10 deg down.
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
    - [23.4, 4.6]                # through the door into room R1
    - [29.8, 6.6]
    - [32.4, 6.6]                # into room R2
    - [35.5, 8.8]
    - [39.0, 8.8]
    - [39.0, 4.0]
    - [35.6, 1.2]
    - [32.4, 4.8]
    - [32.4, 6.6]
    - [29.8, 6.6]                # back through R1
    - [26.0, 7.6]
    - [23.4, 4.6]
    - [20.6, 4.6]                # into the hall
    - [17.2, 3.8]
    - [12.5, 6.2]
    - [4.0, 6.2]
