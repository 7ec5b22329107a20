"""The `ros2 topic`, `ros2 param` and `ros2 bag info` verbs, where no ros2 CLI is installed.

scripts/cell.py parses their arguments. They behave like the ros2 verbs, on the domain of
ROS_DOMAIN_ID: echo takes the publishers' QoS (a latched topic transient local, a
best-effort loop topic best effort); a parameter's VALUE is read as YAML, as ros2 reads it
(3.0 a float, 3 an integer).
"""

import math
import sys
import time

from dualarm_control.nodes.conversions import message_class

DISCOVERY = 2.0        # [s] quiet (no new topic) that ends discovery before listing


def _node(name: str = 'cell_cli'):
    import rclpy

    rclpy.init()
    return rclpy.create_node(name)


def _spin_for(node, seconds: float) -> None:
    import rclpy

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=min(0.05, max(end - time.monotonic(), 0.0)))


def _types_of(node, topic: str, wait: float) -> list[str]:
    end = time.monotonic() + wait
    while True:
        types = dict(node.get_topic_names_and_types()).get(topic)
        if types or time.monotonic() > end:
            return types or []
        _spin_for(node, 0.1)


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


def _qos_for(node, topic: str):
    """Return a QoS that matches the topic's publishers (as ros2 topic echo adapts it)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    offered = [info.qos_profile for info in node.get_publishers_info_by_topic(topic)]
    reliable = bool(offered) and all(p.reliability == ReliabilityPolicy.RELIABLE
                                     for p in offered)
    latched = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                    for p in offered)
    return QoSProfile(depth=100,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def _discover(node, quiet: float = DISCOVERY, longest: float = 10.0) -> None:
    """Spin until the graph's topics stop changing for ``quiet`` s (at most ``longest``).

    Discovery without a daemon: another participant may take seconds to announce itself,
    so a list that is still our own node's alone (/parameter_events, /rosout) waits on.
    """
    own = {'/parameter_events', '/rosout'}
    start = time.monotonic()
    seen, changed = set(), start
    while time.monotonic() - start < longest:
        _spin_for(node, 0.1)
        topics = {topic for topic, _ in node.get_topic_names_and_types()}
        if topics != seen:
            seen, changed = topics, time.monotonic()
        elif time.monotonic() - changed >= quiet and (seen - own or
                                                      time.monotonic() - start >= 3 * quiet):
            return


def topic_list(args) -> int:
    """ros2 topic list [-t]."""
    node = _node()
    _discover(node)
    for topic, types in sorted(node.get_topic_names_and_types()):
        print(f'{topic} [{", ".join(types)}]' if args.show_types else topic)
    return 0


def topic_echo(args) -> int:
    """ros2 topic echo TOPIC: each message as YAML, then ---."""
    node = _node()
    types = _types_of(node, args.topic, args.timeout)
    if not types:
        print(f'cell.py: no publisher of {args.topic} within {args.timeout:g} s',
              file=sys.stderr)
        return 1
    count = 1 if args.once else args.count
    received = []

    def show(message):
        received.append(message)
        if count is None or len(received) <= count:
            print(message_yaml(message))
            print('---', flush=True)

    node.create_subscription(message_class(types[0]), args.topic, show,
                             _qos_for(node, args.topic))
    end = time.monotonic() + args.timeout if count is not None else math.inf
    while (count is None or len(received) < count) and time.monotonic() < end:
        _spin_for(node, 0.05)
    return 0 if count is None or len(received) >= count else 1


def topic_hz(args) -> int:
    """ros2 topic hz TOPIC: the rate every second, over the last --window messages."""
    node = _node()
    types = _types_of(node, args.topic, 5.0)
    if not types:
        print(f'cell.py: no publisher of {args.topic}', file=sys.stderr)
        return 1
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


def _call(node, service_type, name: str, request, timeout: float = 5.0):
    import rclpy

    client = node.create_client(service_type, name)
    if not client.wait_for_service(timeout_sec=timeout):
        raise RuntimeError(f'no service {name} within {timeout:g} s: is the node running?')
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise RuntimeError(f'{name}: no answer within {timeout:g} s')
    return future.result()


def _node_name(name: str) -> str:
    return name if name.startswith('/') else f'/{name}'


def _value_text(value) -> str:
    from rcl_interfaces.msg import ParameterType

    kinds = {ParameterType.PARAMETER_BOOL: ('Boolean', value.bool_value),
             ParameterType.PARAMETER_INTEGER: ('Integer', value.integer_value),
             ParameterType.PARAMETER_DOUBLE: ('Double', value.double_value),
             ParameterType.PARAMETER_STRING: ('String', value.string_value),
             ParameterType.PARAMETER_BOOL_ARRAY: ('Boolean values are',
                                                  list(value.bool_array_value)),
             ParameterType.PARAMETER_INTEGER_ARRAY: ('Integer values are',
                                                     list(value.integer_array_value)),
             ParameterType.PARAMETER_DOUBLE_ARRAY: ('Double values are',
                                                    list(value.double_array_value)),
             ParameterType.PARAMETER_STRING_ARRAY: ('String values are',
                                                    list(value.string_array_value))}
    if value.type not in kinds:
        return 'Parameter not set.'
    kind, shown = kinds[value.type]
    return f'{kind} value is: {shown}' if not kind.endswith('are') else f'{kind}: {shown}'


def param_list(args) -> int:
    """ros2 param list NODE."""
    from rcl_interfaces.srv import ListParameters

    node = _node()
    result = _call(node, ListParameters, f'{_node_name(args.node)}/list_parameters',
                   ListParameters.Request())
    for name in sorted(result.result.names):
        print(f'  {name}')
    return 0


def param_get(args) -> int:
    """ros2 param get NODE NAME."""
    from rcl_interfaces.srv import GetParameters

    node = _node()
    result = _call(node, GetParameters, f'{_node_name(args.node)}/get_parameters',
                   GetParameters.Request(names=[args.name]))
    text = _value_text(result.values[0]) if result.values else 'Parameter not set.'
    print(text)
    return 1 if text == 'Parameter not set.' else 0


def param_set(args) -> int:
    """ros2 param set NODE NAME VALUE (VALUE as YAML)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from dualarm_control.scenario_check import assignment_value

    node = _node()
    value = assignment_value(args.value)
    parameter = Parameter(args.name, value=value).to_parameter_msg()
    result = _call(node, SetParameters, f'{_node_name(args.node)}/set_parameters',
                   SetParameters.Request(parameters=[parameter]))
    outcome = result.results[0]
    if outcome.successful:
        print('Set parameter successful')
        return 0
    print(f'Setting parameter failed: {outcome.reason}', file=sys.stderr)
    return 1


def param_describe(args) -> int:
    """ros2 param describe NODE NAME: type, description, constraints."""
    from rcl_interfaces.srv import DescribeParameters

    node = _node()
    result = _call(node, DescribeParameters, f'{_node_name(args.node)}/describe_parameters',
                   DescribeParameters.Request(names=[args.name]))
    if not result.descriptors:
        print('Parameter not set.', file=sys.stderr)
        return 1
    d = result.descriptors[0]
    print(f'Parameter name: {d.name}')
    print(f'  Type: {_TYPE_NAMES.get(d.type, d.type)}')
    if d.description:
        print(f'  Description: {d.description}')
    print('  Constraints:')
    if d.read_only:
        print('    Read only: true')
    for limits in d.floating_point_range:
        print(f'    Min value: {limits.from_value}\n    Max value: {limits.to_value}')
    for limits in d.integer_range:
        print(f'    Min value: {limits.from_value}\n    Max value: {limits.to_value}')
    return 0


_TYPE_NAMES = {1: 'boolean', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte array',
               6: 'boolean array', 7: 'integer array', 8: 'double array', 9: 'string array'}


def bag_info(args) -> int:
    """ros2 bag info BAG: duration, messages, each topic with its type and count."""
    from mcap.reader import make_reader

    from dualarm_control.bag import bag_file, read_run

    path = bag_file(args.bag)
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    if summary is None or summary.statistics is None:
        print(f'cell.py: {path} has no summary (a recorder killed mid-run): read it with '
              'dualarm_control.bag.read_messages', file=sys.stderr)
        return 1
    stats = summary.statistics
    start, end = stats.message_start_time, stats.message_end_time
    print(f'Files:             {path.name}')
    print(f'Bag size:          {path.stat().st_size / 2 ** 20:.1f} MiB')
    print('Storage id:        mcap')
    print(f'Duration:          {(end - start) * 1e-9:.3f}s')
    print(f'Start:             {start * 1e-9:.9f}')
    print(f'End:               {end * 1e-9:.9f}')
    print(f'Messages:          {stats.message_count}')
    schemas = summary.schemas
    lines = []
    for channel_id, channel in sorted(summary.channels.items(), key=lambda c: c[1].topic):
        type_name = schemas[channel.schema_id].name if channel.schema_id in schemas else ''
        lines.append(f'Topic: {channel.topic} | Type: {type_name} | '
                     f'Count: {stats.channel_message_counts.get(channel_id, 0)} | '
                     f'Serialization Format: {channel.message_encoding}')
    for index, line in enumerate(lines):
        print(('Topic information: ' if index == 0 else ' ' * 19) + line)
    run = read_run(path)
    if run is not None:
        print(f"Run:               {run.get('scenario')}, strategy {run.get('strategy')}, "
              f"{run.get('clock_mode')} (every node's parameters recorded)")
    return 0
