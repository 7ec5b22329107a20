#!/usr/bin/env python3
"""The ros2 verbs a cell user reaches for, where no ros2 command line is installed.

    python scripts/cell.py node list [-a] [-c]
    python scripts/cell.py topic list [-t]
    python scripts/cell.py topic info TOPIC [-v]
    python scripts/cell.py topic echo TOPIC [--once | -n N] [--timeout S] [--qos-... ]
    python scripts/cell.py topic hz TOPIC [--window N] [--duration S]
    python scripts/cell.py service call SERVICE TYPE [VALUES] [--timeout S]
    python scripts/cell.py param list NODE
    python scripts/cell.py param get NODE NAME
    python scripts/cell.py param set NODE NAME VALUE
    python scripts/cell.py param describe NODE NAME
    python scripts/cell.py bag info BAG

Named, behaving and printing like `ros2 node`, `topic`, `service`, `param` and `bag info`, on
the domain of ROS_DOMAIN_ID (run_cell.py prints the one it took; `source scripts/env.sh`
first). echo takes the publishers' QoS (a latched topic transient local, a best-effort loop
topic best effort) unless --qos-* says, and says what it waits for and why nothing came;
VALUE is read as ros2 param set reads it (50.0 a double, 50 an integer); service call's
VALUES are YAML ('{names: [omega]}'). With a system ROS 2 in /opt/ros/jazzy, use the real
`ros2` instead.
"""

import argparse
import math
from pathlib import Path
import sys

from dualarm_sim.bringup.tools.ros2_verbs import (
    bag_info,
    node_list,
    param_describe,
    param_get,
    param_list,
    param_set,
    service_call,
    topic_echo,
    topic_hz,
    topic_info,
    topic_list,
)


def main() -> int:
    """Parse the verb and run it."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    groups = parser.add_subparsers(dest='group', required=True)
    nodes = groups.add_parser('node').add_subparsers(dest='verb', required=True)
    listing = nodes.add_parser('list')
    listing.add_argument('-a', '--all', action='store_true', help='hidden nodes too')
    listing.add_argument('-c', '--count-nodes', action='store_true')
    listing.set_defaults(run=node_list)
    topic = groups.add_parser('topic').add_subparsers(dest='verb', required=True)
    listing = topic.add_parser('list')
    listing.add_argument('-t', '--show-types', action='store_true')
    listing.set_defaults(run=topic_list)
    info = topic.add_parser('info')
    info.add_argument('topic')
    info.add_argument('-v', '--verbose', action='store_true',
                      help="each endpoint's node, GID and QoS")
    info.set_defaults(run=topic_info)
    echo = topic.add_parser('echo')
    echo.add_argument('topic')
    echo.add_argument('--once', action='store_true')
    echo.add_argument('-n', '--count', type=int, default=None)
    echo.add_argument('--timeout', type=float, default=10.0,
                      help='wait this long for a publisher and the messages [s]')
    echo.add_argument('--qos-reliability', choices=('reliable', 'best_effort'))
    echo.add_argument('--qos-durability', choices=('transient_local', 'volatile'))
    echo.add_argument('--qos-depth', type=int, default=100)
    echo.set_defaults(run=topic_echo)
    hz = topic.add_parser('hz')
    hz.add_argument('topic')
    hz.add_argument('--window', type=int, default=10000)
    hz.add_argument('--duration', type=float, default=math.inf, help='stop after this [s]')
    hz.set_defaults(run=topic_hz)
    service = groups.add_parser('service').add_subparsers(dest='verb', required=True)
    call = service.add_parser('call')
    call.add_argument('service_name')
    call.add_argument('service_type')
    call.add_argument('values', nargs='?', default='{}', help="YAML, e.g. '{names: [omega]}'")
    call.add_argument('--timeout', type=float, default=10.0,
                      help='wait this long for the service and its answer [s]')
    call.set_defaults(run=service_call)
    param = groups.add_parser('param').add_subparsers(dest='verb', required=True)
    for verb, run, extra in (('list', param_list, ()), ('get', param_get, ('name',)),
                             ('set', param_set, ('name', 'value')),
                             ('describe', param_describe, ('name',))):
        command = param.add_parser(verb)
        command.add_argument('node')
        for name in extra:
            command.add_argument(name)
        command.set_defaults(run=run)
    bag = groups.add_parser('bag').add_subparsers(dest='verb', required=True)
    info = bag.add_parser('info')
    info.add_argument('bag', type=Path)
    info.set_defaults(run=bag_info)
    args = parser.parse_args()
    try:
        return args.run(args)
    except (RuntimeError, FileNotFoundError) as error:
        print(f'cell.py: {error}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
