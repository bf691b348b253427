#!/usr/bin/python3
"""Writes a tether dataset folder (as `tether sim --out` writes it) as a ROS 1 bag, with ROS's own
Python rosbag (Debian's python3-rosbag): an independent writer for source/rosbag's tests.

  dataset_to_bag.py DATASET OUT.bag [--compression none|bz2|lz4]
                    [--time ouster|velodyne|livox|livox_offset|hesai|robosense|none]
                    [--receive-delay S] [--stamp-offset S] [--extra-points-topic] [--max-points N]
                    [--pose-stamped]
                    [--break point_step|row_step|no_xyz|foreign|garbled|imu_nan|backwards]

Topics: /points (sensor_msgs/PointCloud2: x y z float32, plus the per-point time as the Ouster
driver writes it, `t` uint32 ns, or as the Velodyne driver does, `time` float32 s; Livox's
`timestamp` float64 absolute ns or `offset_time` uint32 ns, Hesai's and RoboSense's `timestamp`
float64 absolute s, each with the intensity and ring of the scans where the driver has them), /imu
(sensor_msgs/Imu), /reference (nav_msgs/Odometry from groundtruth.tum, or with --pose-stamped
geometry_msgs/PoseStamped). Scans are recorded
--receive-delay seconds after their header stamp, as a driver publishes them after the sweep.
Every stamp is shifted by --stamp-offset (ROS 1's C++ rosbag refuses messages recorded at time 0,
which simulated data starts at). --max-points keeps every k-th point of a scan (small fuzz seeds).
--break writes one broken message, for the tests of bad input: the second scan with a point_step 4
bytes too long for its row_step, with a row_step 16 bytes too long for its data, or without a `z`
field; a std_msgs/String after the tenth IMU sample on /imx (foreign, for the test to rename it) or
on /imu (garbled: in the Imu connection); the tenth IMU sample with a NaN; or the
200th stamped 1 s earlier. --robot-frames gives the bag a robot's frames: /tf_static with
base_link -> imu and base_link -> lidar, and the reference as /tf (map -> base_link) and as
/reference Odometry poses of base_link.
"""
import argparse
import math
import os
import struct

import rosbag
import rospy
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry
from tf2_msgs.msg import TFMessage
from sensor_msgs.msg import Imu, PointCloud2, PointField
from std_msgs.msg import String


PCD_TYPES = {('F', '4'): 'f', ('F', '8'): 'd', ('U', '1'): 'B', ('U', '2'): 'H', ('U', '4'): 'I', ('I', '4'): 'i'}


def read_pcd(path):
    """A binary PCD (as tether's DatasetWriter writes it): the field names, and one tuple a point."""
    with open(path, 'rb') as f:
        header = {}
        while True:
            line = f.readline().decode('ascii').strip()
            if not line or line.startswith('#'):
                continue
            key, _, value = line.partition(' ')
            header[key] = value.split()
            if key == 'DATA':
                break
        assert header['DATA'] == ['binary'], path
        fields = header['FIELDS']
        fmt = '<' + ''.join(PCD_TYPES[(t, z)] for t, z in zip(header['TYPE'], header['SIZE']))
        n = int(header['POINTS'][0])
        size = struct.calcsize(fmt)
        data = f.read(size * n)
        return fields, [struct.unpack_from(fmt, data, i * size) for i in range(n)]


OFFSET = 0.0


def stamp(t):
    ns = int(round((t + OFFSET) * 1e9))
    return rospy.Time(secs=ns // 1000000000, nsecs=ns % 1000000000)


# The per-point layouts of the drivers: (name, datatype, struct format) after x y z float32 (an
# intensity or ring only when the folder's scans have one), and how each writes a point's time
# `rel` (seconds from the scan's stamp `t`). ouster and velodyne keep to the time field alone.
LAYOUTS = {
    'ouster': [('t', PointField.UINT32, 'I')],
    'velodyne': [('time', PointField.FLOAT32, 'f')],
    'livox': [('intensity', PointField.FLOAT32, 'f'), ('tag', PointField.UINT8, 'B'), ('line', PointField.UINT8, 'B'),
              ('timestamp', PointField.FLOAT64, 'd')],
    'livox_offset': [('intensity', PointField.FLOAT32, 'f'), ('offset_time', PointField.UINT32, 'I')],
    'hesai': [('intensity', PointField.FLOAT32, 'f'), ('timestamp', PointField.FLOAT64, 'd'), ('ring', PointField.UINT16, 'H')],
    'robosense': [('intensity', PointField.FLOAT32, 'f'), ('ring', PointField.UINT16, 'H'), ('timestamp', PointField.FLOAT64, 'd')],
    'none': [('intensity', PointField.FLOAT32, 'f')],  # a depth camera's: no per-point time
}


def time_value(name, convention, t, rel):
    if name == 't' or name == 'offset_time':
        return int(round(rel * 1e9))  # uint32 ns from the stamp
    if name == 'time':
        return rel  # float32 s from the stamp
    if convention == 'livox':
        return (t + OFFSET) * 1e9 + rel * 1e9  # float64 ns since the epoch
    return t + OFFSET + rel  # float64 s since the epoch


def cloud_message(t, fields, points, convention):
    msg = PointCloud2()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = 'lidar'
    index = {name: i for i, name in enumerate(fields)}
    layout = [(n, d, f) for n, d, f in LAYOUTS[convention] if n not in ('intensity', 'ring') or n in index]
    fmt = '<fff'
    msg.fields = [PointField('x', 0, PointField.FLOAT32, 1), PointField('y', 4, PointField.FLOAT32, 1),
                  PointField('z', 8, PointField.FLOAT32, 1)]
    for name, datatype, code in layout:  # packed: offsets as struct lays them out with '<'
        msg.fields.append(PointField(name, struct.calcsize(fmt), datatype, 1))
        fmt += code
    step = struct.calcsize(fmt)
    out = bytearray()
    for p in points:
        rel = p[index['t']] if 't' in index else 0.0
        values = [p[index['x']], p[index['y']], p[index['z']]]
        for name, _, _ in layout:
            if name in ('intensity', 'ring'):
                values.append(p[index[name]])
            elif name in ('tag', 'line'):
                values.append(0)
            else:
                values.append(time_value(name, convention, t, rel))
        out += struct.pack(fmt, *values)
    msg.height = 1
    msg.width = len(points)
    msg.point_step = step
    msg.row_step = step * len(points)
    msg.is_bigendian = False
    msg.is_dense = True
    msg.data = bytes(out)
    return msg


def quaternion_about_z(angle):
    return [0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2)]


def pose_matrix(t, q):
    """4x4 rows of the pose with translation t and quaternion q (x y z w, normalized here)."""
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w), t[0]],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w), t[1]],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y), t[2]],
            [0.0, 0.0, 0.0, 1.0]]


def compose(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def invert(T):
    R = [[T[j][i] for j in range(3)] for i in range(3)]
    t = [-sum(R[i][k] * T[k][3] for k in range(3)) for i in range(3)]
    return [R[0] + [t[0]], R[1] + [t[1]], R[2] + [t[2]], [0.0, 0.0, 0.0, 1.0]]


def translation(T):
    return [T[0][3], T[1][3], T[2][3]]


def matrix_quaternion(T):
    w = math.sqrt(max(0.0, 1.0 + T[0][0] + T[1][1] + T[2][2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1.0 + T[0][0] - T[1][1] - T[2][2])) / 2, T[2][1] - T[1][2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - T[0][0] + T[1][1] - T[2][2])) / 2, T[0][2] - T[2][0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - T[0][0] - T[1][1] + T[2][2])) / 2, T[1][0] - T[0][1])
    return [x, y, z, w]


def transform_stamped(when, parent, child, T):
    t = TransformStamped()
    t.header.stamp = when
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = translation(T)
    q = t.transform.rotation
    q.x, q.y, q.z, q.w = matrix_quaternion(T)
    return t


def dataset_extrinsic(dataset):
    """dataset.yaml's T_imu_lidar: [x, y, z, qx, qy, qz, qw] (identity when absent)."""
    path = os.path.join(dataset, 'dataset.yaml')
    for line in open(path) if os.path.exists(path) else []:
        if line.startswith('T_imu_lidar:'):
            v = [float(x) for x in line.split('[')[1].split(']')[0].split(',')]
            return pose_matrix(v[:3], v[3:])
    return pose_matrix([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('dataset')
    parser.add_argument('out')
    parser.add_argument('--compression', default='none', choices=['none', 'bz2', 'lz4'])
    parser.add_argument('--time', default='ouster', choices=sorted(LAYOUTS))
    parser.add_argument('--receive-delay', type=float, default=0.05)
    parser.add_argument('--stamp-offset', type=float, default=1000.0)
    parser.add_argument('--extra-points-topic', action='store_true', help='a second PointCloud2 topic')
    parser.add_argument('--max-points', type=int, default=0, help='at most this many points a scan (0: all)')
    parser.add_argument('--pose-stamped', action='store_true', help='the reference as geometry_msgs/PoseStamped')
    parser.add_argument('--robot-frames', action='store_true',
                        help='a robot\'s frames: /tf_static base_link -> imu and base_link -> lidar, the reference as /tf '
                             'map -> base_link and /reference with child base_link')
    parser.add_argument('--break', dest='broken', default='',
                        choices=['', 'point_step', 'row_step', 'no_xyz', 'foreign', 'garbled', 'imu_nan', 'backwards'])
    args = parser.parse_args()
    global OFFSET
    OFFSET = args.stamp_offset

    scans = os.path.join(args.dataset, 'scans')
    stamps = [float(l) for l in open(os.path.join(scans, 'stamps.txt')) if l.strip() and not l.startswith('#')]
    files = sorted(f for f in os.listdir(scans) if f.endswith('.pcd'))
    assert len(files) == len(stamps), 'stamps.txt and the scans disagree'
    # A robot's base frame, somewhere off the IMU: T_base_imu.
    T_base_imu = pose_matrix([0.3, -0.1, 0.25], quaternion_about_z(0.7))
    T_imu_lidar = dataset_extrinsic(args.dataset)
    with rosbag.Bag(args.out, 'w', compression=args.compression) as bag:
        if args.robot_frames:
            tf = TFMessage()
            for child, T in (('imu', T_base_imu), ('lidar', compose(T_base_imu, T_imu_lidar))):
                tf.transforms.append(transform_stamped(stamp(0.0), 'base_link', child, T))
            bag.write('/tf_static', tf, stamp(0.0))
        imu = 0
        for line in open(os.path.join(args.dataset, 'imu.csv')):
            if not line.strip() or line.startswith('#'):
                continue
            v = [float(x) for x in line.split(',')]
            msg = Imu()
            msg.header.stamp = stamp(v[0])
            msg.header.frame_id = 'imu'
            msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = v[1:4]
            msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = v[4:7]
            received = msg.header.stamp
            imu += 1
            if args.broken == 'imu_nan' and imu == 10:
                msg.linear_acceleration.x = float('nan')
            if args.broken == 'backwards' and imu == 200:
                msg.header.stamp = stamp(v[0] - 1.0)
            bag.write('/imu', msg, received)
            if args.broken == 'foreign' and imu == 10:  # its own connection: the test renames the topic /imu
                bag.write('/imx', String(data='not an IMU sample'), received)
            if args.broken == 'garbled' and imu == 10:  # Python's rosbag keys connections by topic: the Imu's
                bag.write('/imu', String(data='not an IMU sample'), received)
        for i, (t, name) in enumerate(zip(stamps, files)):
            fields, points = read_pcd(os.path.join(scans, name))
            if args.max_points > 0:
                points = points[::max(1, (len(points) + args.max_points - 1) // args.max_points)]
            msg = cloud_message(t, fields, points, args.time)
            if i == 1 and args.broken == 'point_step':
                msg.point_step += 4
            elif i == 1 and args.broken == 'row_step':
                msg.row_step += 16
            elif i == 1 and args.broken == 'no_xyz':
                msg.fields[2].name = 'w'
            bag.write('/points', msg, stamp(t + args.receive_delay))
            if args.extra_points_topic:
                bag.write('/points_front', msg, stamp(t + args.receive_delay))
        for line in open(os.path.join(args.dataset, 'groundtruth.tum')):
            if not line.strip() or line.startswith('#'):
                continue
            v = [float(x) for x in line.split()]
            msg = Odometry()
            msg.header.stamp = stamp(v[0])
            msg.header.frame_id = 'map'
            msg.child_frame_id = 'imu'
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            if args.robot_frames:  # the base's pose, T_world_base = T_world_imu * T_base_imu^-1
                T = compose(pose_matrix(v[1:4], v[4:8]), invert(T_base_imu))
                msg.child_frame_id = 'base_link'
                (p.x, p.y, p.z), (q.x, q.y, q.z, q.w) = translation(T), matrix_quaternion(T)
                bag.write('/tf', TFMessage(transforms=[transform_stamped(msg.header.stamp, 'map', 'base_link', T)]),
                          msg.header.stamp)
            else:
                p.x, p.y, p.z = v[1:4]
                q.x, q.y, q.z, q.w = v[4:8]
            if args.pose_stamped:
                msg = PoseStamped(header=msg.header, pose=msg.pose.pose)
            bag.write('/reference', msg, msg.header.stamp)


if __name__ == '__main__':
    main()
