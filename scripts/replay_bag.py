#!/usr/bin/env python3
"""Replay an MCAP bag: republish its serialized messages with their recorded timing and QoS.

    python scripts/replay_bag.py BAG [--rate R] [--loop] [--topics T ...] [--clock]
                                     [--timing stamps|log] [--domain-id N]

Each topic gets a publisher of its recorded type with the QoS its publishers offered (the
bag's ``offered_qos_profiles``, history and depth included: a latched topic, /load_estimate
or /sim/load_parameters, is published transient local keeping its newest message, so that a
node started later gets that one only, as in the run), and the raw CDR bytes go out
unchanged. A bag that does not say how many messages a topic kept (rosbag2's, or the
recorder's before it wrote the depth) has a latched topic keep 1, as the cell's latched
publishers do, and any other 1000. They are spaced by their stamps, the simulation's time (--timing
stamps, the default: --rate 1 is the simulation's real time), or by the recording's wall
clock (--timing log), divided by --rate (0: as fast as possible). --clock also publishes
/clock with the recorded stamps (and skips a recorded /clock), so that a node with
use_sim_time follows the run's time. Feed a recorded run to one node: start it on the same
ROS_DOMAIN_ID, then replay its inputs. A --topics name the bag does not have is refused
with the list of those it has.
"""

import argparse
import os
from pathlib import Path
import sys
import time

from dualarm_sim.bringup.bag import (
    BEST_EFFORT,
    KEEP_ALL,
    KEEP_LAST,
    TRANSIENT_LOCAL,
    bag_file,
    offered_profile,
    read_messages,
    read_topics,
)

LATCHED_DEPTH = 1           # a latched topic's depth where the bag does not say (LATCHED_QOS)
DEPTH = 1000                # any other topic's


def main() -> int:
    """Parse the options and replay."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('bag', type=Path, nargs='?',
                        help='the bag: its folder (rosbag2 layout) or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='speed factor (default 1; 0: as fast as possible)')
    parser.add_argument('--loop', action='store_true', help='start again at the end')
    parser.add_argument('--topics', nargs='*', default=None, help='only these topics')
    parser.add_argument('--clock', action='store_true',
                        help='publish /clock with the recorded stamps (the simulation time)')
    parser.add_argument('--timing', choices=('stamps', 'log'), default='stamps',
                        help="space the messages by their stamps (the simulation's time, "
                             "default) or by the recording's wall clock")
    parser.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID')
    parser.add_argument('--wait-for-subscribers', type=float, default=2.0, metavar='S',
                        help='before sending, wait up to S seconds until every topic has a '
                             'subscriber matched (default 2)')
    args = parser.parse_args()
    # `--topics /a /b BAG`: the bag is the path among the names (a topic is no file)
    files = [t for t in args.topics or () if t.endswith('.mcap') or Path(t).exists()]
    if args.bag is None and len(files) == 1:
        args.topics.remove(files[0])
        args.bag = Path(files[0])
    if args.bag is None:
        parser.error('the bag (a folder or an .mcap file) is required')
    try:
        args.bag = bag_file(args.bag)              # a bag folder's .mcap, or the file
    except FileNotFoundError as error:
        print(f'replay_bag: {error}', file=sys.stderr)
        return 1
    if args.rate < 0:
        print('replay_bag: --rate must be >= 0', file=sys.stderr)
        return 1
    recorded = read_topics(args.bag)
    unknown = sorted(set(args.topics or ()) - set(recorded))
    if unknown:
        print(f'replay_bag: {args.bag} has no topic {", ".join(unknown)}; it has: '
              f'{", ".join(sorted(recorded))}', file=sys.stderr)
        return 2
    if args.domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain_id)

    import importlib

    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from dualarm_control.nodes import conversions

    rclpy.init()
    node = rclpy.create_node('bag_player')
    publishers = {}
    clock_pub = (node.create_publisher(Clock, '/clock', QoSProfile(depth=100))
                 if args.clock else None)
    for topic, (type_name, qos_text) in recorded.items():
        if (args.topics and topic not in args.topics) or (args.clock and topic == '/clock'):
            continue
        package, _, name = type_name.split('/')
        msg_type = getattr(importlib.import_module(f'{package}.msg'), name)
        offered = offered_profile(qos_text)
        latched = offered.durability == TRANSIENT_LOCAL
        if offered.history == KEEP_ALL:
            history, depth = HistoryPolicy.KEEP_ALL, DEPTH
        elif offered.history == KEEP_LAST and offered.depth > 0:
            history, depth = HistoryPolicy.KEEP_LAST, offered.depth
        else:                                       # the bag does not say
            history, depth = HistoryPolicy.KEEP_LAST, LATCHED_DEPTH if latched else DEPTH
        qos = QoSProfile(history=history, depth=depth,
                         reliability=(ReliabilityPolicy.BEST_EFFORT
                                      if offered.reliability == BEST_EFFORT
                                      else ReliabilityPolicy.RELIABLE),
                         durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                     else DurabilityPolicy.VOLATILE))
        publishers[topic] = node.create_publisher(msg_type, topic, qos)
    deadline = time.monotonic() + args.wait_for_subscribers
    while time.monotonic() < deadline and not all(
            pub.get_subscription_count() > 0 for pub in publishers.values()):
        rclpy.spin_once(node, timeout_sec=0.05)
    sent = 0
    try:
        while True:
            start_wall, start, simulated, clock = time.monotonic(), None, None, None
            for topic, _, data, log_time, stamp in read_messages(args.bag):
                if topic not in publishers:
                    continue
                if stamp != log_time:                    # a header's stamp (else the log time)
                    simulated = stamp if simulated is None else max(simulated, stamp)
                now = log_time if args.timing == 'log' else simulated
                if now is not None:
                    start = now if start is None else start
                    if args.rate > 0:
                        delay = start_wall + (now - start) * 1e-9 / args.rate - time.monotonic()
                        if delay > 0:
                            time.sleep(delay)
                if clock_pub is not None and simulated is not None and simulated != clock:
                    clock = simulated                    # once per new time, before its messages
                    clock_pub.publish(Clock(clock=conversions.nanoseconds_to_stamp(clock)))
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
