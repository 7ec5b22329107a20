"""The graph as the verbs find it: a hidden node, discovery without a daemon, the QoS to match.

node list lives here too: it is discovery and nothing more.
"""

import os
import time

# [s] quiet (no new topic or node) that ends discovery before listing: longer than Fast
# DDS's participant announcement period (3 s), for one that missed the first exchange
DISCOVERY = 3.5
OWN_TOPICS = frozenset({'/parameter_events', '/rosout'})   # every node's, ours too


def _node(name: str = '_cell_cli'):
    """Return a node of this process, hidden (a leading _) as ros2's own nodes are."""
    import rclpy

    rclpy.init()
    return rclpy.create_node(name)


def _domain() -> str:
    return os.environ.get('ROS_DOMAIN_ID', '0')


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


def _qos_for(node, topic: str, reliability: str | None = None,
             durability: str | None = None, depth: int = 100):
    """Return a QoS that matches the topic's publishers (as ros2 topic echo adapts it).

    ``reliability`` ('reliable', 'best_effort') and ``durability`` ('transient_local',
    'volatile'), when given, are taken as asked, as ros2 topic echo --qos-* takes them.
    """
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    offered = [info.qos_profile for info in node.get_publishers_info_by_topic(topic)]
    reliable = bool(offered) and all(p.reliability == ReliabilityPolicy.RELIABLE
                                     for p in offered)
    latched = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                    for p in offered)
    return QoSProfile(
        depth=depth,
        reliability=(ReliabilityPolicy[reliability.upper()] if reliability else
                     ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy[durability.upper()] if durability else
                    DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE))


def _policy(policy) -> str:
    return policy.name.lower().replace('_', ' ')


def _qos_text(qos) -> str:
    """Return a QoS as 'reliable, volatile, depth 100'."""
    return f'{_policy(qos.reliability)}, {_policy(qos.durability)}, depth {qos.depth}'


def _qos_mismatches(offered, asked) -> list[str]:
    """Return why a publisher's QoS ``offered`` cannot serve a subscription's ``asked``."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    problems = []
    if (asked.reliability == ReliabilityPolicy.RELIABLE
            and offered.reliability == ReliabilityPolicy.BEST_EFFORT):
        problems.append('asked reliable, it offers best effort')
    if (asked.durability == DurabilityPolicy.TRANSIENT_LOCAL
            and offered.durability == DurabilityPolicy.VOLATILE):
        problems.append('asked transient local, it offers volatile')
    return problems


def _discover(node, quiet: float = DISCOVERY, longest: float = 10.0) -> None:
    """Spin until the graph's topics stop changing for ``quiet`` s (at most ``longest``)."""
    _settle(node, lambda: {topic for topic, _ in node.get_topic_names_and_types()},
            lambda topics: topics - OWN_TOPICS, quiet, longest)


def _settle(node, observe, ready, quiet: float = DISCOVERY, longest: float = 10.0) -> None:
    """Spin until ``observe()`` stops changing for ``quiet`` s (at most ``longest``).

    Discovery without a daemon: another participant may take seconds to announce itself,
    so while ``ready(seen)`` is false (our own node's topics alone, say) it waits on, up to
    3 ``quiet``.
    """
    start = time.monotonic()
    seen, changed = None, start
    while time.monotonic() - start < longest:
        _spin_for(node, 0.1)
        now = observe()
        if now != seen:
            seen, changed = now, time.monotonic()
        elif time.monotonic() - changed >= quiet and (ready(seen) or
                                                      time.monotonic() - start >= 3 * quiet):
            return


def _full_name(namespace: str, name: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


def node_list(args) -> int:
    """ros2 node list [-a] [-c]: fully qualified names, sorted; hidden ones with -a."""
    node = _node()
    own = node.get_fully_qualified_name()

    def names() -> set[str]:
        return {_full_name(namespace, name)
                for name, namespace in node.get_node_names_and_namespaces()
                if args.all or not name.startswith('_')} - {own}

    _settle(node, names, bool)
    listed = sorted(names())
    if args.count_nodes:
        print(len(listed))
    elif listed:
        print(*listed, sep='\n')
    return 0
