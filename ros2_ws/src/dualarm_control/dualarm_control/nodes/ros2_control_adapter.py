"""ros2_control_adapter: a ros2_control cell's topics as the cell's, and its commands back.

Takes joint_state_broadcaster's joint states (``<role>_joint_states_topic``, default
``/joint_states``: one topic for both arms, or one each) and force_torque_sensor_broadcaster's
wrenches (``<role>_wrench_topic``), and publishes the cell's ``leader/joint_states``,
``follower/joint_states`` (JointState, names ``<role>_joint_1..6`` in the cell's order) and
``leader/wrench``, ``follower/wrench`` (WrenchStamped in ``<role>_ft_sensor``, the wrench
the load exerts on the arm). Takes the cell's ``leader/effort_command`` and
``follower/effort_command`` (JointState, name + effort) and publishes each to its
JointGroupEffortController (``<role>_command_topic``, std_msgs/Float64MultiArray in the
controller's joint order, no stamp). The cell's names are relative, so ``-r __ns:=/cell1``
moves them with the node; ros2_control's are parameters. The mapping (names, signs,
order, stamps) is :mod:`dualarm_control.ros2_control_mapping`.

A message that cannot be mapped (a joint missing, an unknown name, a non-finite value, a
wrong frame, a stamp out of order) is refused with its reason on /diagnostics and in the
log, and nothing of it goes on: a command missing a joint is not sent, the controller keeps
its last one. An arm whose states come while its commands do not is stale on
/diagnostics (ERROR).
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import NodeHealth, wall_timer
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.ros2_control_mapping import (
    ADAPTER_PARAMETERS,
    ROLES,
    MappingError,
    Ros2ControlMapping,
)
from dualarm_control.transport.qos import LOOP_QOS, loop_input_qos
from dualarm_control.transport.runner import run_node

# ros2_control's broadcasters publish reliable (rclcpp's SystemDefaultsQoS): taken best
# effort, which any writer matches, as the cell's realtime loop takes its inputs; its
# controllers subscribe with the same defaults, which only a reliable writer matches
DRIVER_INPUT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
DRIVER_COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class Ros2ControlAdapter(Node):
    """ROS shell around :class:`dualarm_control.ros2_control_mapping.Ros2ControlMapping`."""

    def __init__(self) -> None:
        """Declare parameters, check the wiring, connect both sides."""
        super().__init__('ros2_control_adapter')
        self._mapping = mapping = Ros2ControlMapping(declare_all(self, ADAPTER_PARAMETERS))
        self.health = NodeHealth(self)
        self.forwarded = {kind: 0 for kind in ('states', 'wrenches', 'commands')}
        self.health.extra = lambda: dict(self.forwarded)
        arms = mapping.arms
        self._state_pubs = {role: self.create_publisher(JointState, f'{role}/joint_states',
                                                        LOOP_QOS) for role in ROLES}
        self._wrench_pubs = {role: self.create_publisher(WrenchStamped, f'{role}/wrench',
                                                         LOOP_QOS) for role in ROLES}
        self._command_pubs = {role: self.create_publisher(
            Float64MultiArray, arms[role].command_topic, DRIVER_COMMAND_QOS) for role in ROLES}
        self._state_subs = [self.create_subscription(
            JointState, topic, lambda msg, topic=topic: self.joint_state_callback(topic, msg),
            DRIVER_INPUT_QOS) for topic in mapping.topics]
        self._wrench_subs = [self.create_subscription(
            WrenchStamped, arms[role].wrench_topic,
            lambda msg, role=role: self.wrench_callback(role, msg), DRIVER_INPUT_QOS)
            for role in ROLES]
        self._command_subs = [self.create_subscription(
            JointState, f'{role}/effort_command',
            lambda msg, role=role: self.command_callback(role, msg),
            loop_input_qos('realtime')) for role in ROLES]
        self._command_watchdogs = {role: self.health.watch(
            f'{role}/effort_command', mapping.command_timeout,
            'the effort controller keeps applying the last command') for role in ROLES}
        self._state_times = dict.fromkeys(ROLES, -math.inf)   # wall time of each arm's last
        self._watchdog_timer = wall_timer(self, min(0.1, mapping.command_timeout / 2),
                                          self.watchdog_callback)
        for role in ROLES:
            arm = arms[role]
            self.get_logger().info(
                f'{role}: {arm.state_topic} ({arm.driver_joints[0]} ...), {arm.wrench_topic} '
                f"({arm.wrench_frame}{', negated' if arm.wrench_sign < 0 else ''}) -> "
                f'{role}/joint_states, {role}/wrench; {role}/effort_command -> '
                f'{arm.command_topic} {list(arm.command_joints)}')

    def joint_state_callback(self, topic: str, msg: JointState) -> None:
        """Forward each arm of a driver joint state as the cell's joint state."""
        try:
            stamp, arms = self._mapping.joint_states(
                topic, conversions.stamp_to_nanoseconds(msg.header.stamp), msg.name,
                msg.position, msg.velocity, msg.effort)
        except MappingError as error:
            self.health.reject(topic, str(error))
            return
        header_stamp = conversions.nanoseconds_to_stamp(stamp)
        for role, state in arms.items():
            if not self.health.in_order(f'{role}/joint_states', stamp):
                continue
            self._state_pubs[role].publish(conversions.make_joint_state(
                self._mapping.arms[role].joints, header_stamp, state.position, state.velocity,
                state.effort))
            self.forwarded['states'] += 1
            self._state_times[role] = time.monotonic()

    def wrench_callback(self, role: str, msg: WrenchStamped) -> None:
        """Forward a broadcaster's wrench with the cell's sign and frame."""
        topic = self._mapping.arms[role].wrench_topic
        w = msg.wrench
        try:
            stamp, wrench = self._mapping.wrench(
                role, conversions.stamp_to_nanoseconds(msg.header.stamp), msg.header.frame_id,
                (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z))
        except MappingError as error:
            self.health.reject(topic, str(error))
            return
        if not self.health.in_order(topic, stamp):
            return
        self._wrench_pubs[role].publish(conversions.make_wrench_stamped(
            wrench, conversions.nanoseconds_to_stamp(stamp),
            self._mapping.arms[role].sensor_frame))
        self.forwarded['wrenches'] += 1

    def command_callback(self, role: str, msg: JointState) -> None:
        """Send a cell command whole to its effort controller, in the controller's order."""
        topic = f'{role}/effort_command'
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        try:
            effort = conversions.joint_values(msg, 'effort', self._mapping.arms[role].joints)
            data = self._mapping.command(role, stamp, effort)
        except (conversions.MessageError, MappingError) as error:
            self.health.reject(topic, str(error))
            return
        if not self.health.in_order(topic, stamp):
            return
        self._command_pubs[role].publish(Float64MultiArray(data=data))
        self._command_watchdogs[role].feed()
        self.forwarded['commands'] += 1

    def watchdog_callback(self) -> None:
        """Mark an arm's commands stale while its states come and its commands do not."""
        now = time.monotonic()
        for role in ROLES:
            self.health.check(f'{role}/effort_command',
                              now - self._state_times[role] <= self._mapping.command_timeout)


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(Ros2ControlAdapter, 'ros2_control_adapter', args)


if __name__ == '__main__':
    main()
