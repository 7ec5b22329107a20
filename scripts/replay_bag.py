#!/usr/bin/env python3
"""Replay an MCAP bag: republish its serialized messages with their original timing.

    python scripts/replay_bag.py BAG [--rate R] [--loop] [--topics T ...] [--clock]
                                     [--domain-id N]

Each topic gets a publisher of its recorded type and the raw CDR bytes go out unchanged,
spaced as their log times were (divided by --rate; 0 sends as fast as possible). --clock
also publishes /clock from the bag's log time (and skips a recorded /clock). Feed a
recorded run to one node: start it on the same ROS_DOMAIN_ID, then replay its inputs.
"""

import argparse
import os
from pathlib import Path
import sys
import time

from dualarm_control.bag import read_messages


def main() -> int:
    """Parse the options and replay."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('bag', type=Path, help='the .mcap file')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='speed factor (default 1; 0: as fast as possible)')
    parser.add_argument('--loop', action='store_true', help='start again at the end')
    parser.add_argument('--topics', nargs='*', default=None, help='only these topics')
    parser.add_argument('--clock', action='store_true', help='publish /clock from the bag')
    parser.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID')
    parser.add_argument('--wait-for-subscribers', type=float, default=2.0, metavar='S',
                        help='before sending, wait up to S seconds until every topic has a '
                             'subscriber matched (default 2)')
    args = parser.parse_args()
    if not args.bag.is_file():
        print(f'replay_bag: no such bag: {args.bag}', file=sys.stderr)
        return 1
    if args.rate < 0:
        print('replay_bag: --rate must be >= 0', file=sys.stderr)
        return 1
    if args.domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain_id)

    import importlib

    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from dualarm_control.nodes import conversions

    rclpy.init()
    node = rclpy.create_node('bag_player')
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    publishers = {}
    clock_pub = node.create_publisher(Clock, '/clock', qos) if args.clock else None
    types = {}
    for topic, type_name, *_ in read_messages(args.bag):
        if (not args.topics or topic in args.topics) and not (args.clock
                                                              and topic == '/clock'):
            types.setdefault(topic, type_name)
    for topic, type_name in types.items():
        package, _, name = type_name.split('/')
        msg_type = getattr(importlib.import_module(f'{package}.msg'), name)
        publishers[topic] = node.create_publisher(msg_type, topic, qos)
    deadline = time.monotonic() + args.wait_for_subscribers
    while time.monotonic() < deadline and not all(
            pub.get_subscription_count() > 0 for pub in publishers.values()):
        rclpy.spin_once(node, timeout_sec=0.05)
    sent = 0
    try:
        while True:
            start_wall, start_log = time.monotonic(), None
            for topic, _, data, log_time, _ in read_messages(args.bag):
                if topic not in publishers:
                    continue
                start_log = log_time if start_log is None else start_log
                if args.rate > 0:
                    due = start_wall + (log_time - start_log) * 1e-9 / args.rate
                    delay = due - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                if clock_pub is not None:
                    clock_pub.publish(Clock(clock=conversions.nanoseconds_to_stamp(log_time)))
                publishers[topic].publish(data)
                sent += 1
            if not args.loop:
                break
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(f'replayed {sent} messages on {len(publishers)} topics')
    return 0


if __name__ == '__main__':
    sys.exit(main())
