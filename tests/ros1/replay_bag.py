#!/usr/bin/env python3
"""Publishes a ROS 1 bag's messages on a live master with ROS's own rospy, paced by their record
times (as `rosbag play` does), for source/ros1's tests: an independent publisher.

  replay_bag.py BAG [--rate R] [--topics /points /imu] [--start-delay S] [--loops N]
                [--skip-after S --resume-after S [--skip-topics /points]]

--points-delay S publishes each cloud S seconds after its record time, as a driver publishes a
sweep once it is complete (a simulated bag's record time is the sweep's start).
--log FILE writes "topic stamp wall" for every message published (header stamp, time.time() just
after publish()), for end-to-end latency: tools/bench_latency.sh.
--skip-after/--resume-after leave a gap in the replay (no message of --skip-topics, default all,
between those record-time offsets): a sensor that goes silent and comes back. --loops replays the
bag that many times from the same publishers, as `rosbag play --loop` does: the stamps jump back.
"""
import argparse
import collections
import time

import rosbag
import rospy


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('bag')
    parser.add_argument('--rate', type=float, default=1.0)
    parser.add_argument('--topics', nargs='*', default=None)
    parser.add_argument('--start-delay', type=float, default=1.0, help='seconds for subscribers to connect')
    parser.add_argument('--skip-after', type=float, default=None)
    parser.add_argument('--resume-after', type=float, default=None)
    parser.add_argument('--skip-topics', nargs='*', default=None)
    parser.add_argument('--loops', type=int, default=1)
    parser.add_argument('--points-delay', type=float, default=0.0, help='publish /points this much after its record time')
    parser.add_argument('--log', default=None, help='write "topic stamp wall" per published message')
    args = parser.parse_args()
    rospy.init_node('tether_test_replay', anonymous=True, disable_signals=True)
    bag = rosbag.Bag(args.bag)
    topics = args.topics or list(bag.get_type_and_topic_info().topics.keys())
    publishers = {}
    for topic, message, _ in bag.read_messages(topics=topics):  # each topic's class, from its first message
        if topic not in publishers:
            latch = topic == '/tf_static'  # as robot_state_publisher latches it
            publishers[topic] = rospy.Publisher(topic, type(message), queue_size=1000, tcp_nodelay=True, latch=latch)
        if len(publishers) == len(topics):
            break
    time.sleep(args.start_delay)
    log = open(args.log, 'w', buffering=1 << 16) if args.log else None
    sent = 0
    for _ in range(args.loops):
        first = None
        wall_start = time.monotonic()
        delayed = collections.deque()  # clouds held back by --points-delay, in order

        def publish(offset, topic, message):
            delay = wall_start + offset / args.rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            publishers[topic].publish(message)
            if log is not None and hasattr(message, 'header'):
                log.write('%s %.9f %.6f\n' % (topic, message.header.stamp.to_sec(), time.time()))
            return 1

        for topic, message, t in bag.read_messages(topics=topics):
            offset = t.to_sec() - (first if first is not None else t.to_sec())
            if first is None:
                first = t.to_sec()
            if args.skip_after is not None and args.skip_after <= offset < args.resume_after and (
                    args.skip_topics is None or topic in args.skip_topics):
                continue
            if topic == '/points' and args.points_delay > 0:
                delayed.append((offset + args.points_delay, topic, message))
                continue
            while delayed and delayed[0][0] <= offset:
                sent += publish(*delayed.popleft())
            sent += publish(offset, topic, message)
        while delayed:
            sent += publish(*delayed.popleft())
    time.sleep(0.5)
    if log is not None:
        log.close()
    print(sent)


if __name__ == '__main__':
    main()
