"""ros2 service call: the request filled from YAML, the answer or a timeout."""

import importlib
import sys

from dualarm_control.nodes.conversions import message_class
from dualarm_sim.bringup.tools.ros2_verbs.graph import _domain, _full_name, _node


def service_class(type_name: str):
    """Return the Python class of a service type 'pkg/srv/Name' (or 'pkg/Name')."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'srv', parts[1]]
    try:
        service_type = getattr(importlib.import_module('.'.join(parts[:-1])), parts[-1])
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise RuntimeError(f'{type_name}: the passed service type is invalid') from None
    if not (hasattr(service_type, 'Request') and hasattr(service_type, 'Response')):
        raise RuntimeError(f'{type_name}: the passed type is not a service')
    return service_type


def fill_message(message, values) -> None:
    """Set a message's fields from a dict of YAML values, nested messages by nested dicts.

    What rosidl_runtime_py.set_message_fields does (that package is not among the wheels):
    an unknown field raises, an integer given to a float field is taken as a float.
    """
    if values is None:
        return
    if not isinstance(values, dict):
        raise ValueError(f'expected a mapping of field names, got {values!r}')
    types = message.get_fields_and_field_types()
    for field, value in values.items():
        if field not in types:
            raise ValueError(f'{type(message).__name__} has no field {field!r}')
        current = getattr(message, field)
        if hasattr(current, 'get_fields_and_field_types'):
            fill_message(current, value)
            continue
        if types[field] in ('float', 'double') and isinstance(value, int):
            value = float(value)
        elif types[field].startswith('sequence<') and '/' in types[field]:
            # 'sequence<pkg/Name>' or 'sequence<pkg/Name, 5>'
            package, *_, name = types[field][len('sequence<'):].split(',')[0].rstrip('>') \
                .split('/')
            item_type = message_class(f'{package}/msg/{name}')
            items = []
            for item_values in value:
                item = item_type()
                fill_message(item, item_values)
                items.append(item)
            value = items
        setattr(message, field, value)


def _served_types(node, service: str) -> list[str]:
    """Return the types ``service`` is served as by the graph's nodes (clients left out)."""
    own = node.get_fully_qualified_name()
    return sorted({kind for name, namespace in node.get_node_names_and_namespaces()
                   if _full_name(namespace, name) != own
                   for served, kinds in node.get_service_names_and_types_by_node(name,
                                                                                 namespace)
                   if served == service for kind in kinds})


def service_call(args) -> int:
    """ros2 service call SERVICE TYPE [VALUES]: the request and the response as ros2 prints.

    Unlike ros2 it gives up, with exit status 1, when the service does not appear or does
    not answer within ``args.timeout`` s.
    """
    import rclpy
    import yaml

    service_type = service_class(args.service_type)
    request = service_type.Request()
    try:
        fill_message(request, yaml.safe_load(args.values))
    except (ValueError, TypeError, AttributeError, AssertionError, yaml.YAMLError) as error:
        print(f'Failed to populate field: {error}', file=sys.stderr)
        return 1
    node = _node()
    client = node.create_client(service_type, args.service_name)
    if not client.service_is_ready():
        print('waiting for service to become available...', flush=True)
        if not client.wait_for_service(timeout_sec=args.timeout):
            offered = _served_types(node, args.service_name)
            print(f'cell.py: service {args.service_name} did not appear within '
                  f'{args.timeout:g} s on ROS_DOMAIN_ID={_domain()}' +
                  (f' as a {args.service_type} (it is a {", ".join(offered)})' if offered
                   else ': is its node running?'), file=sys.stderr)
            return 1
    print(f'requester: making request: {request!r}\n', flush=True)
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
    if not future.done():
        print(f'cell.py: {args.service_name}: no answer within {args.timeout:g} s',
              file=sys.stderr)
        return 1
    print(f'response:\n{future.result()!r}\n')
    return 0
