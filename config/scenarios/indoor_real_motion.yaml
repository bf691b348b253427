# indoor_real_motion: real hand-held motion in the simulated indoor floor. The trajectory and the
# IMU are a real recording (../shared/data/imu/real_imu_with_trajectory: a LiDAR-inertial
# estimate at 10 Hz of a rig's IMU, and that IMU at 100 Hz, on one Unix clock; CC BY-NC-SA,
# evaluation only, so it is referred to here and not copied). The poses are taken to be of the
# IMU frame, and the recorded samples to be in it; the Kinect's scans are ray-cast along them.
#
# Fitting it in: the recording is 237 s of slow walking (0.19 m/s on average) over 7 x 9 m that
# climbs 3.6 m (stairs), so neither all of it nor its height fits one 3 m floor; it is not scaled
# (real motion stays real). The 80 s from 15 s into the file stay within 0.53 m of height
# (0.30-0.82 m in the file); placed in room N2 (yaw 140 deg, the window's centroid at (20.5, 17.5))
# the walk keeps at least 1.7 m from the room's walls and furniture, 1.15-1.67 m above the floor.
#
# Gravity: the recorded accelerometer, rotated by the poses and averaged over the window, points
# 0.12 deg off the file's +z (0.05 deg over the whole file): the file's frame is level, and the
# trajectory is not levelled (level: false; `level: true` would rotate it by that much).
# The rig's IMU is camera-like (measured: it walks along its +z, gravity along its +y), so the
# Kinect sits with its optical axes along the IMU's, tilted 10 deg down.
name: indoor_real_motion
description: "indoor floor, Azure Kinect on a real hand-held trajectory with its recorded IMU (80 s, room N2)"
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
  yaw_deg: 140
  offset: [20.029, 14.971, 0.85]   # the window's centroid (1.26, -2.24) to (20.5, 17.5)
