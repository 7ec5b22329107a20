"""ros2 topic list, info, echo and hz."""

import math
import sys
import time

from dualarm_control.nodes.conversions import message_class
from dualarm_sim.bringup.tools.ros2_verbs.graph import (
    OWN_TOPICS,
    _discover,
    _domain,
    _full_name,
    _node,
    _qos_for,
    _qos_mismatches,
    _qos_text,
    _settle,
    _spin_for,
    _types_of,
)

QUIET_WARNING = 1.0    # [s] without a message before echo says what it waits for


def message_yaml(message, indent: str = '') -> str:
    """Return a message as `ros2 topic echo` prints it (YAML, field by field)."""
    lines = []
    for field in message.get_fields_and_field_types():
        value = getattr(message, field)
        if hasattr(value, 'get_fields_and_field_types'):
            lines.append(f'{indent}{field}:')
            lines.append(message_yaml(value, indent + '  '))
        elif isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
            items = list(value.tolist() if hasattr(value, 'tolist') else value)
            if items and hasattr(items[0], 'get_fields_and_field_types'):
                lines.append(f'{indent}{field}:')
                for item in items:
                    body = message_yaml(item, indent + '  ').splitlines()
                    lines.append(f'{indent}- {body[0].lstrip()}')
                    lines += [f'{indent}  {line[len(indent) + 2:]}' for line in body[1:]]
            else:
                lines.append(f'{indent}{field}:' + ('' if items else ' []'))
                lines += [f'{indent}- {_scalar(item)}' for item in items]
        else:
            lines.append(f'{indent}{field}: {_scalar(value)}')
    return '\n'.join(lines)


def _scalar(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return repr(value) if value == '' or ':' in value or value.strip() != value else value
    return str(value)


def _endpoint_names(infos) -> str:
    return ', '.join(sorted(_full_name(i.node_namespace, i.node_name) for i in infos))


def _why_silent(node, topic: str, asked, subscription) -> str:
    """Return why no message of ``topic`` came: no publisher, a QoS mismatch, or a quiet one."""
    publishers = node.get_publishers_info_by_topic(topic)
    if not publishers:
        subscriptions = [i for i in node.get_subscriptions_info_by_topic(topic)
                         if _full_name(i.node_namespace, i.node_name)
                         != node.get_fully_qualified_name()]
        return (f'no publisher of {topic} (only subscriptions: '
                f'{_endpoint_names(subscriptions) or "none"})')
    refused = {_full_name(i.node_namespace, i.node_name): _qos_mismatches(i.qos_profile, asked)
               for i in publishers}
    if all(refused.values()):
        return (f'QoS mismatch: subscribed {_qos_text(asked)}; ' +
                '; '.join(f'{name}: {", ".join(problems)}'
                          for name, problems in sorted(refused.items())))
    return (f'{len(publishers)} publisher(s) ({_endpoint_names(publishers)}), '
            f'{subscription.get_publisher_count()} matched, sent nothing')


def topic_list(args) -> int:
    """ros2 topic list [-t]."""
    node = _node()
    _discover(node)
    for topic, types in sorted(node.get_topic_names_and_types()):
        print(f'{topic} [{", ".join(types)}]' if args.show_types else topic)
    return 0


def topic_info(args) -> int:
    """ros2 topic info TOPIC [-v]: type, publisher and subscription counts, each endpoint."""
    node = _node()
    own = node.get_fully_qualified_name()

    def endpoints(kind):
        return [info for info in kind(args.topic)
                if _full_name(info.node_namespace, info.node_name) != own]

    def graph() -> tuple:
        gids = {bytes(info.endpoint_gid) for kind in (node.get_publishers_info_by_topic,
                                                      node.get_subscriptions_info_by_topic)
                for info in endpoints(kind)}
        topics = {topic for topic, _ in node.get_topic_names_and_types()}
        return topics, gids

    _settle(node, graph, lambda seen: args.topic in seen[0] or seen[0] - OWN_TOPICS)
    types = dict(node.get_topic_names_and_types()).get(args.topic)
    if not types:
        print(f"Unknown topic '{args.topic}'", file=sys.stderr)
        return 1
    end = '\n\n' if args.verbose else '\n'
    publishers = endpoints(node.get_publishers_info_by_topic)
    subscriptions = endpoints(node.get_subscriptions_info_by_topic)
    print(f'Type: {types[0] if len(types) == 1 else types}', end=end)
    print(f'Publisher count: {len(publishers)}', end=end)
    for info in publishers if args.verbose else ():
        print(info, end=end)
    print(f'Subscription count: {len(subscriptions)}', end=end)
    for info in subscriptions if args.verbose else ():
        print(info, end=end)
    return 0


def topic_echo(args) -> int:
    """ros2 topic echo TOPIC: each message as YAML, then ---; says why none came."""
    node = _node()
    types = _types_of(node, args.topic, args.timeout)
    if not types:
        print(f'cell.py: no publisher of {args.topic} within {args.timeout:g} s (the topic is '
              f'not on the graph of ROS_DOMAIN_ID={_domain()})', file=sys.stderr)
        return 1
    count = 1 if args.once else args.count
    received = []

    def show(message):
        received.append(message)
        if count is None or len(received) <= count:
            print(message_yaml(message))
            print('---', flush=True)

    qos = _qos_for(node, args.topic, args.qos_reliability, args.qos_durability, args.qos_depth)
    subscription = node.create_subscription(message_class(types[0]), args.topic, show, qos)
    start = time.monotonic()
    end = start + args.timeout if count is not None else math.inf
    told = False
    while (count is None or len(received) < count) and time.monotonic() < end:
        _spin_for(node, 0.05)
        if not told and not received and time.monotonic() - start >= QUIET_WARNING:
            told = True
            print(f'cell.py: waiting for {args.topic} [{types[0]}]: '
                  f'{node.count_publishers(args.topic)} publisher(s), subscribed '
                  f'{_qos_text(qos)}', file=sys.stderr, flush=True)
    if count is None or len(received) >= count:
        return 0
    if received:
        print(f'cell.py: {len(received)} of {count} messages on {args.topic} within '
              f'{args.timeout:g} s', file=sys.stderr)
    else:
        print(f'cell.py: no message on {args.topic} within {args.timeout:g} s: '
              f'{_why_silent(node, args.topic, qos, subscription)}',
              file=sys.stderr)
    return 1


PUBLISHER_WAIT = 5.0   # [s] hz: the longest it waits to discover a publisher


def topic_hz(args) -> int:
    """ros2 topic hz TOPIC: the rate every second, over the last --window messages."""
    node = _node()
    types = _types_of(node, args.topic, 5.0)
    if not types:
        print(f'cell.py: no publisher of {args.topic}', file=sys.stderr)
        return 1
    # the topic may be known from a subscription alone: its publisher's discovery can take
    # a participant announcement period (3 s) longer; the windows start once it is known
    deadline = time.monotonic() + PUBLISHER_WAIT
    while node.count_publishers(args.topic) == 0 and time.monotonic() < deadline:
        _spin_for(node, 0.1)
    arrivals: list[float] = []
    node.create_subscription(message_class(types[0]), args.topic,
                             lambda _: arrivals.append(time.monotonic()),
                             _qos_for(node, args.topic))
    end = time.monotonic() + args.duration
    next_print = time.monotonic() + 1.0
    while time.monotonic() < end:
        _spin_for(node, 0.05)
        if time.monotonic() >= next_print:
            next_print += 1.0
            _print_rate(arrivals[-args.window - 1:])
    return 0 if len(arrivals) > 1 else 1


def _print_rate(arrivals: list[float]) -> None:
    if len(arrivals) < 2:
        print('no new messages')
        return
    gaps = [b - a for a, b in zip(arrivals, arrivals[1:], strict=False)]
    mean = sum(gaps) / len(gaps)
    std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
    print(f'average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s '
          f'std dev: {std:.5f}s window: {len(gaps) + 1}', flush=True)
