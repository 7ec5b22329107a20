"""leader_position_controller: the leader carries the object along its path by position control.

Answers every ``/leader/joint_states`` message (state k, stamped t_k) at once with
``/leader/effort_command`` stamped t_k: one exchange a step, in lockstep and in realtime.
Also publishes, stamped t_k, ``/leader/joint_reference`` (JointState: q_d [rad], qd_d
[rad/s]) and ``/leader/tracking`` (dualarm_msgs/LeaderTracking: eps of Eq. 24, delta, the
joints at their limit of Eq. 23). The trajectory runs on the states' stamps (sim time in
lockstep), from ``trajectory_start``.

With Strategy 1 the supervisor sends the leader its share F1 of the known load on
``/leader/feedforward_wrench`` (WrenchStamped in ``world`` about its origin, or in the
leader's sensor frame; zero by default), fed forward as T1 = B1 + J1^T F1; state k uses the
one of step k-1, waited for in lockstep when ``wait_for_feedforward`` is set
(exchange.PreviousStepInput). With ``clock_mode: realtime`` only the newest state is
answered (its input keeps the newest message) and nothing is waited for.

A joint state with missing or unknown joints, non-finite values or mismatched lengths is
rejected (counted, warned about) and gets no answer: without commands the drives hold.
"""

from __future__ import annotations

import time

from geometry_msgs.msg import Vector3, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dualarm_control.config import ConfigError, resolve, settings_from
from dualarm_control.exchange import PreviousStepInput, to_nanoseconds
from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import NodeHealth, log_function, wall_timer
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.position_control import LEADER_PARAMETERS, LeaderController, LeaderGains
from dualarm_control.trajectory import trajectory_from_parameters
from dualarm_control.transport.qos import LOOP_QOS, loop_input_qos
from dualarm_control.transport.runner import run_node
from dualarm_msgs.msg import LeaderTracking

TUNABLE = ('omega', 'zeta', 'position_error_bound')


class LeaderPositionController(Node):
    """ROS shell around :class:`dualarm_control.position_control.LeaderController`."""

    def __init__(self) -> None:
        """Declare parameters, load the leader's own model, subscribe its joint states."""
        super().__init__('leader_position_controller')
        self._values = values = declare_all(self, LEADER_PARAMETERS)
        self._controller = LeaderController.from_parameters(values)
        self._arm = self._controller.arm
        self._names = self._arm.joint_names
        if len(values['q_i']) != self._arm.nq:
            raise ConfigError(f"parameter 'q_i' needs {self._arm.nq} values, got "
                              f"{len(values['q_i'])}")
        self._trajectory = trajectory_from_parameters(values)
        self._start = float(values['trajectory_start'])
        self._bound = float(values['position_error_bound'])
        self._torque_limits = self._arm.torque_limits.tolist()
        self.health = NodeHealth(self)
        self._command_pub = self.create_publisher(JointState, 'leader/effort_command', LOOP_QOS)
        self._reference_pub = self.create_publisher(JointState, 'leader/joint_reference',
                                                    LOOP_QOS)
        self._tracking_pub = self.create_publisher(LeaderTracking, 'leader/tracking', LOOP_QOS)
        lockstep = values['clock_mode'] == 'lockstep'
        self._realtime = not lockstep
        inputs = loop_input_qos(values['clock_mode'])
        self._state_sub = self.create_subscription(JointState, 'leader/joint_states',
                                                   self.joint_state_callback, inputs)
        self._feedforward = PreviousStepInput(
            to_nanoseconds(float(values['control_period'])),
            float(values['feedforward_timeout']),
            lockstep and bool(values['wait_for_feedforward']),
            self.resolve_topic_name('leader/feedforward_wrench'), log_function(self.get_logger()))
        self._pending: tuple[JointState, object, object] | None = None   # waits for F1
        self._feedforward_sub = self.create_subscription(
            WrenchStamped, 'leader/feedforward_wrench', self.feedforward_callback, inputs)
        if self._feedforward.wait:
            self._wait_timer = wall_timer(self, 0.05, self._answer_pending)
        self.health.on_restart = self._feedforward.forget
        self.health.extra = self._feedforward.diagnostics
        self.add_on_set_parameters_callback(self.parameters_callback)
        self.get_logger().info(
            f"{values['leader_arm']} leader, trajectory {values['trajectory']}, omega "
            f"{values['omega']:g} rad/s, delta {self._bound * 1e3:.4f} mm")

    def parameters_callback(self, parameters) -> SetParametersResult:
        """Accept new gains or delta at run time if valid; keep the old ones otherwise."""
        changed = {p.name: p.value for p in parameters if p.name in TUNABLE}
        try:
            values = resolve(LEADER_PARAMETERS, {**self._values, **changed})
            gains = settings_from(LeaderGains, values)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._values = values
        self._controller = LeaderController(self._arm, gains)
        self._bound = float(values['position_error_bound'])
        return SetParametersResult(successful=True)

    def feedforward_callback(self, msg: WrenchStamped) -> None:
        """Take the supervisor's feed-forward share F1; answer a state that waited for it."""
        allowed = ('world', self._arm.sensor_frame)
        if msg.header.frame_id not in allowed:
            self.health.reject('leader/feedforward_wrench',
                         f'frame_id {msg.header.frame_id!r} is not one of {allowed}')
            return
        try:
            conversions.wrench_to_array(msg.wrench)
        except conversions.MessageError as error:
            self.health.reject('leader/feedforward_wrench', str(error))
            return
        self._feedforward.add(conversions.stamp_to_nanoseconds(msg.header.stamp), msg,
                              time.monotonic())
        self._answer_pending()

    def joint_state_callback(self, msg: JointState) -> None:
        """Answer state k with the command, the reference and the tracking, stamped t_k."""
        try:
            q = conversions.joint_values(msg, 'position', self._names)
            qd = conversions.joint_values(msg, 'velocity', self._names)
        except conversions.MessageError as error:
            self.health.reject('leader/joint_states', str(error))
            return
        if not self.health.in_order('leader/joint_states',
                                    conversions.stamp_to_nanoseconds(msg.header.stamp)):
            return
        self._pending = (msg, q, qd)
        self._answer_pending()

    def _answer_pending(self) -> None:
        """Answer the newest state once its feed-forward is in (or not waited for)."""
        if self._pending is None:
            return
        msg, q, qd = self._pending
        stamp = msg.header.stamp
        feedforward, wait = self._feedforward.for_state(conversions.stamp_to_nanoseconds(stamp),
                                                        time.monotonic())
        if wait:
            return
        self._pending = None
        t = conversions.stamp_to_nanoseconds(stamp) * 1e-9 - self._start
        desired = self._trajectory.sample(t)
        wrench = (None if feedforward is None else conversions.wrench_in_frame(
            feedforward, self._arm.placement(q, self._arm.sensor_frame)))
        output = self._controller.update(q, qd, desired, wrench)
        command = conversions.make_joint_state(self._names, stamp, effort=output.torque)
        if self._realtime:
            self._command_pub.publish(command)      # the plant's deadline is the next tick
        # lockstep: reference and tracking first, the supervisor needs them for step k and
        # the plant moves on to k+1 as soon as the command is in
        self._reference_pub.publish(conversions.make_joint_state(
            self._names, stamp, position=desired.q, velocity=desired.qd))
        x, y, z = (float(v) for v in output.position_error)
        self._tracking_pub.publish(LeaderTracking(
            header=conversions.make_header(stamp, 'world'),
            position_error=Vector3(x=x, y=y, z=z),
            position_error_norm=output.error_norm, position_error_bound=self._bound,
            error_exceeds_bound=output.error_norm > self._bound,
            joint_names=list(self._names), joint_position_error=desired.q - q,
            torque_required=output.torque_required, torque_limit=self._torque_limits,
            joint_at_torque_limit=output.at_limit.tolist()))
        if not self._realtime:
            self._command_pub.publish(command)


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(LeaderPositionController, 'leader_position_controller', args)


if __name__ == '__main__':
    main()
