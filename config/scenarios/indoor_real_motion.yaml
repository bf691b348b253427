# indoor_real_motion: real hand-held motion in the simulated indoor floor. The trajectory and the
# IMU are a real recording (../shared/data/imu/real_imu_with_trajectory: a LiDAR-inertial
# estimate at 10 Hz of a rig's IMU, and that IMU at 100 Hz, on one Unix clock; CC BY-NC-SA,
# evaluation only, so it is referred to here and not copied). The poses are taken to be of the
# IMU frame, and the recorded samples to be in it; the Kinect's scans are ray-cast along them.
#
# Fitting it in: the recording is 237 s of slow walking (0.19 m/s on average) over 7 x 9 m that
# climbs 3.6 m (stairs), so neither all of it nor its height fits one 3 m floor; it is not scaled
# (real motion stays real). The 80 s from 15 s into the file stay within 0.53 m of height
# (0.30-0.82 m in the file). Placed in the hall (yaw 60 deg, the window's centroid at (7, 5)) the
# walk stays between the furniture, at least 0.5 m from it and the walls (x 3.6-12.5, y 3.1-8.3),
# 1.15-1.67 m above the floor. The middle of an empty room fits it more loosely (room N2: 1.7 m
# clear) but there, within the Kinect's 5.5 m, one direction goes unseen for tens of seconds and
# the estimate slides along it (ATE 7.4 m); the hall's furniture keeps every direction in view.
#
# Gravity: the recorded accelerometer, rotated by the poses and averaged over the window, points
# 0.12 deg off the file's +z (0.05 deg over the whole file): the file's frame is level, and the
# trajectory is not levelled (level: false; `level: true` would rotate it by that much).
# The rig's IMU is camera-like (measured: it walks along its +z, gravity along its +y), so the
# Kinect sits with its optical axes along the IMU's, tilted 10 deg down.
name: indoor_real_motion
description: "indoor floor, Azure Kinect on a real hand-held trajectory with its recorded IMU (80 s in the hall)"
seed: 14
world: indoor
sensor:
  type: kinect
  # Optical frame (z forward, x right, y down) to the camera-like IMU, tilted 10 deg down.
  T_imu_lidar: { xyz: [0.05, -0.032, 0.002], rpy_deg: [-10, 0, 0] }
imu:
  file: ../../../shared/data/imu/real_imu_with_trajectory/imu.txt
map:
  spacing: 0.08
  noise: 0.005
trajectory:
  file: ../../../shared/data/imu/real_imu_with_trajectory/traj.txt
  start: 15                        # s after the file's first pose (stamp 1647090478.400633)
  duration: 80
  yaw_deg: 60
  offset: [4.418, 5.018, 0.85]     # the window's centroid (1.28, -2.24) to (7, 5)
