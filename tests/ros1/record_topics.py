#!/usr/bin/env python3
"""Records what tether's sink/ros1 publishes, with ROS's own rospy: one JSON line per message of
/tether/odometry, /tether/pose, /tf and /diagnostics, until SIGTERM or --seconds pass.

  record_topics.py OUT.jsonl [--seconds S]
"""
import json
import sys
import threading
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from tf2_msgs.msg import TFMessage


def main():
    out = open(sys.argv[1], 'w', buffering=1)
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 and sys.argv[2] == '--seconds' else 60.0
    lock = threading.Lock()

    def write(record):
        with lock:
            out.write(json.dumps(record) + '\n')

    def pose_of(p):
        return [p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]

    def on_odometry(m):
        received = time.time()  # before anything else: the end-to-end latency ends here
        write({'topic': 'odometry', 'stamp': m.header.stamp.to_sec(), 'received': received, 'frame': m.header.frame_id,
               'child': m.child_frame_id, 'pose': pose_of(m.pose.pose), 'covariance': list(m.pose.covariance)})

    def on_pose(m):
        write({'topic': 'pose', 'stamp': m.header.stamp.to_sec(), 'frame': m.header.frame_id, 'pose': pose_of(m.pose.pose)})

    def on_tf(m):
        for t in m.transforms:
            write({'topic': 'tf', 'stamp': t.header.stamp.to_sec(), 'frame': t.header.frame_id, 'child': t.child_frame_id,
                   'translation': [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]})

    def on_diagnostics(m):
        for s in m.status:
            write({'topic': 'diagnostics', 'stamp': m.header.stamp.to_sec(), 'name': s.name, 'level': int.from_bytes(s.level, 'little')
                   if isinstance(s.level, bytes) else int(s.level), 'message': s.message})

    rospy.init_node('tether_test_record', anonymous=True)
    rospy.Subscriber('/tether/odometry', Odometry, on_odometry, queue_size=1000)
    rospy.Subscriber('/tether/pose', PoseWithCovarianceStamped, on_pose, queue_size=1000)
    rospy.Subscriber('/tf', TFMessage, on_tf, queue_size=1000)
    rospy.Subscriber('/diagnostics', DiagnosticArray, on_diagnostics, queue_size=1000)
    print('ready', flush=True)  # subscribed: the test starts the replay on this line
    try:
        rospy.sleep(seconds)
    except rospy.ROSInterruptException:  # SIGTERM or SIGINT: the test is done
        pass


if __name__ == '__main__':
    main()
