"""ros2 param list, get, set and describe, over the nodes' parameter services."""

import sys

from dualarm_sim.bringup.tools.ros2_verbs.graph import _node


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


def parameter_value(text: str):
    """Return a VALUE of `ros2 param set` as the ParameterValue ros2 sends for it.

    As ros2param's get_parameter_value: YAML 1.1 (yaml.safe_load), so 50 is an integer, 50.0
    and 1.0e-3 doubles, true a boolean, [1.0, 2.0] a double array; anything else (1e3 and
    1.0e3, which YAML 1.1 reads as text, a mixed list, a mapping, null) the text itself, as a
    string.
    """
    from rcl_interfaces.msg import ParameterType, ParameterValue
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    kinds = ((bool, ParameterType.PARAMETER_BOOL, 'bool_value'),
             (int, ParameterType.PARAMETER_INTEGER, 'integer_value'),
             (float, ParameterType.PARAMETER_DOUBLE, 'double_value'))
    arrays = ((bool, ParameterType.PARAMETER_BOOL_ARRAY, 'bool_array_value'),
              (int, ParameterType.PARAMETER_INTEGER_ARRAY, 'integer_array_value'),
              (float, ParameterType.PARAMETER_DOUBLE_ARRAY, 'double_array_value'),
              (str, ParameterType.PARAMETER_STRING_ARRAY, 'string_array_value'))
    for python_type, kind, field in kinds:
        if isinstance(value, python_type):
            return ParameterValue(type=kind, **{field: value})
    if isinstance(value, list):
        for python_type, kind, field in arrays:
            if all(isinstance(item, python_type) for item in value):
                return ParameterValue(type=kind, **{field: value})
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=text)


def _refusal_hint(node, target: str, name: str, text: str, sent,
                  reason: str) -> str | None:
    """Return a line on what to write instead, for a refusal the node explains tersely."""
    from rcl_interfaces.srv import DescribeParameters

    if 'read-only' in reason or 'read only' in reason:
        return (f'{name} is read-only: it is fixed at start (a scenario or parameters file, '
                f'or run_cell.py -p {target.lstrip("/")}.{name}:=VALUE)')
    if 'type' not in reason.lower():
        return None
    described = _call(node, DescribeParameters, f'{target}/describe_parameters',
                      DescribeParameters.Request(names=[name])).descriptors
    if not described:
        return None
    wanted = _TYPE_NAMES.get(described[0].type, str(described[0].type))
    given = _TYPE_NAMES.get(sent.type, str(sent.type))
    article = 'an' if given[0] in 'aeiou' else 'a'
    hint = (f'{name} is a {wanted} parameter; {text!r} was read as {article} {given}, as ros2 '
            'param set reads it')
    if wanted == 'double' and given in ('integer', 'string'):
        hint += ' (write a double with a point: 50.0, 1.0e-3)'
    return hint


def param_set(args) -> int:
    """ros2 param set NODE NAME VALUE (VALUE read as ros2 reads it: see parameter_value).

    A refusal is ros2's "Setting parameter failed: REASON" on stderr (exit status 1, where
    ros2 exits 0); an undeclared NAME is named, and a type or read-only refusal gets a line
    on what to do instead.
    """
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters

    node = _node()
    target = _node_name(args.node)
    sent = parameter_value(args.value)
    result = _call(node, SetParameters, f'{target}/set_parameters',
                   SetParameters.Request(parameters=[Parameter(name=args.name, value=sent)]))
    outcome = result.results[0]
    if outcome.successful:
        print('Set parameter successful' + (f': {outcome.reason}' if outcome.reason else ''))
        return 0
    reason = outcome.reason
    if 'undeclared' in reason or 'not declared' in reason:
        # rclpy's reason names no parameter ("... undeclared parameter(s): []")
        reason = f"parameter '{args.name}' not declared on {target}"
    print(f'Setting parameter failed: {reason}', file=sys.stderr)
    hint = _refusal_hint(node, target, args.name, args.value, sent, reason)
    if hint:
        print(f'cell.py: {hint}', file=sys.stderr)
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
