"""The `ros2 node`, `topic`, `service`, `param` and `bag info` verbs, where no ros2 CLI is.

scripts/cell.py parses their arguments. They behave like the ros2 verbs, on the domain of
ROS_DOMAIN_ID, and print what they print: echo takes the publishers' QoS (a latched topic
transient local, a best-effort loop topic best effort) unless told one, and says what it
waits for and why nothing came; a VALUE of param set is read as ros2 param set reads it
(YAML: 50 an integer, 50.0 a double, 1e3 a string); service call fills the request from
YAML and gives up after a timeout.

One module per verb group: graph (the node, discovery and QoS they share, and node list),
topic, service, param and bag.
"""

from dualarm_sim.bringup.tools.ros2_verbs.bag import bag_info
from dualarm_sim.bringup.tools.ros2_verbs.graph import DISCOVERY, OWN_TOPICS, node_list
from dualarm_sim.bringup.tools.ros2_verbs.param import (
    param_describe,
    param_get,
    param_list,
    param_set,
    parameter_value,
)
from dualarm_sim.bringup.tools.ros2_verbs.service import (
    fill_message,
    service_call,
    service_class,
)
from dualarm_sim.bringup.tools.ros2_verbs.topic import (
    QUIET_WARNING,
    message_yaml,
    topic_echo,
    topic_hz,
    topic_info,
    topic_list,
)

__all__ = [
    'DISCOVERY',
    'OWN_TOPICS',
    'QUIET_WARNING',
    'bag_info',
    'fill_message',
    'message_yaml',
    'node_list',
    'param_describe',
    'param_get',
    'param_list',
    'param_set',
    'parameter_value',
    'service_call',
    'service_class',
    'topic_echo',
    'topic_hz',
    'topic_info',
    'topic_list',
]
