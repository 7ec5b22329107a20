"""follower_force_controller: the follower holds on to the object by force control (Fig. 2).

Answers state k (``/follower/joint_states`` and ``/follower/wrench`` stamped t_k, both
needed) with ``/follower/effort_command`` stamped t_k, and publishes the wrench error F_f of
Eq. 27 on ``/follower/wrench_error`` (sensor frame). The wrench it exerts on the load is
the desired wrench (``/follower/desired_wrench``, latched, default zero) plus the
compensating wrench dF1 of the supervisor (``/follower/compensation_wrench``, default zero;
older than ``compensation_timeout`` it falls back to zero). Both are WrenchStamped in the
follower's sensor frame (``follower_ft_sensor``) or in ``world`` (about the world origin).

A state answered once is answered again with the same command if it is sent again (the
lockstep plant resends unanswered states): the integral does not count it twice. The
integral and the acceleration's backward difference span the time since the state answered
before (exchange.StepPeriod). State k uses the compensating wrench of step k-1, waited for
in lockstep when ``wait_for_compensation`` is set (exchange.PreviousStepInput); with
``clock_mode: realtime`` its inputs keep the newest message only, and nothing is waited for.

Watchdog: a joint state whose wrist reading does not come within ``wrench_timeout`` (wall
time) is answered by holding position with the model's gravity torques
(force_control.hold_torque) until readings return; then force control restarts with its
integral cleared. Each transition is logged and shown on ``/diagnostics``.

``force_kp`` and ``force_ki`` can be set at run time (``param set``): checked as at start
(their ranges, ``force_ki * control_period < 1``), refused with the reason otherwise (the
old gains stay), used from the next step on with the integral kept. The rest is read-only.
"""

from __future__ import annotations

import time

from geometry_msgs.msg import WrenchStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dualarm_control.config import resolve, settings_from
from dualarm_control.exchange import PreviousStepInput, StepPeriod, to_nanoseconds
from dualarm_control.force_control import (
    FOLLOWER_PARAMETERS,
    FollowerController,
    FollowerGains,
    hold_torque,
)
from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import NodeHealth, log_function, wall_timer
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.transport.qos import LATCHED_QOS, LOOP_QOS, loop_input_qos
from dualarm_control.transport.runner import run_node

TUNABLE = ('force_kp', 'force_ki')


class FollowerForceController(Node):
    """ROS shell around :class:`dualarm_control.force_control.FollowerController`."""

    def __init__(self) -> None:
        """Declare parameters, load the follower's own model, subscribe its inputs."""
        super().__init__('follower_force_controller')
        self._values = values = declare_all(self, FOLLOWER_PARAMETERS)
        self._controller = FollowerController.from_parameters(values)
        self._arm = self._controller.arm
        self._names = self._arm.joint_names
        self._sensor_frame = self._arm.sensor_frame
        period = float(values['control_period'])
        self._period = StepPeriod(period)           # what the law's step spans
        # the newest state by stamp: (q, qd, its header stamp)
        self._states: dict[int, tuple[np.ndarray, np.ndarray, object]] = {}
        self._wrenches: dict[int, np.ndarray] = {}
        self._desired: WrenchStamped | None = None
        self._step_ns = to_nanoseconds(period)
        # state k uses the compensating wrench of step k-1, as the design's lockstep says
        lockstep = values['clock_mode'] == 'lockstep'
        self._compensations = PreviousStepInput(
            self._step_ns, float(values['compensation_timeout']),
            lockstep and bool(values['wait_for_compensation']),
            self.resolve_topic_name('follower/compensation_wrench'),
            log_function(self.get_logger()))
        self._answered: tuple[int, JointState] | None = None
        self.health = NodeHealth(self)
        self._wrench_watchdog = self.health.watch(
            'follower/wrench', float(values['wrench_timeout']),
            'holding position with gravity torques, force control off')
        self._hold_q: np.ndarray | None = None     # where the arm holds while it is stale
        # states (resent ones too) arm the wrench's watchdog: a paused plant stales nothing
        self._state_watchdog = self.health.watch(
            'follower/joint_states', float(values['wrench_timeout']), 'nothing to answer')
        self._command_pub = self.create_publisher(JointState, 'follower/effort_command', LOOP_QOS)
        self._error_pub = self.create_publisher(WrenchStamped, 'follower/wrench_error', LOOP_QOS)
        inputs = loop_input_qos(values['clock_mode'])
        self._subs = [
            self.create_subscription(JointState, 'follower/joint_states',
                                     self.joint_state_callback, inputs),
            self.create_subscription(WrenchStamped, 'follower/wrench', self.wrench_callback,
                                     inputs),
            self.create_subscription(WrenchStamped, 'follower/desired_wrench',
                                     self.desired_wrench_callback, LATCHED_QOS),
            self.create_subscription(WrenchStamped, 'follower/compensation_wrench',
                                     self.compensation_wrench_callback, inputs),
        ]
        self._wait_timer = wall_timer(self, 0.05, self.wait_timer_callback)
        self.health.on_restart = self.restart
        self.health.extra = self._compensations.diagnostics
        self.add_on_set_parameters_callback(self.parameters_callback)
        self.get_logger().info(f"{values['follower_arm']} follower, kp {values['force_kp']:g}, "
                               f"ki {values['force_ki']:g} 1/s")

    def parameters_callback(self, parameters) -> SetParametersResult:
        """Accept new force gains at run time if valid (next step on); keep the old ones if not."""
        changed = {p.name: p.value for p in parameters if p.name in TUNABLE}
        if not changed:
            return SetParametersResult(successful=True)
        try:
            values = resolve(FOLLOWER_PARAMETERS, {**self._values, **changed})
            self._controller.set_gains(settings_from(FollowerGains, values, 'force_'))
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._values = values
        self.get_logger().info(f"gains set: kp {values['force_kp']:g}, "
                               f"ki {values['force_ki']:g} 1/s")
        return SetParametersResult(successful=True)

    def restart(self) -> None:
        """Drop what belongs to the old run (time started again)."""
        self._controller.reset()
        self._period.reset()
        self._compensations.forget()
        self._states, self._wrenches, self._answered, self._hold_q = {}, {}, None, None

    # --- inputs ------------------------------------------------------------------------
    def _check_frame(self, msg: WrenchStamped, topic: str,
                     allowed: tuple[str, ...]) -> np.ndarray | None:
        """Return the message's wrench (6,) if its frame is allowed and it is valid, else None."""
        if msg.header.frame_id not in allowed:
            self.health.reject(topic, f'frame_id {msg.header.frame_id!r} is not one of {allowed}')
            return None
        try:
            return conversions.wrench_to_array(msg.wrench)
        except conversions.MessageError as error:
            self.health.reject(topic, str(error))
            return None

    def joint_state_callback(self, msg: JointState) -> None:
        """Keep state k's joints; answer when its wrench is in too."""
        try:
            q = conversions.joint_values(msg, 'position', self._names)
            qd = conversions.joint_values(msg, 'velocity', self._names)
        except conversions.MessageError as error:
            self.health.reject('follower/joint_states', str(error))
            return
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        if not self.health.in_order('follower/joint_states', stamp):
            return
        self._states = {stamp: (q, qd, msg.header.stamp)}
        self._state_watchdog.feed()
        if self._wrench_watchdog.last is None:
            self._wrench_watchdog.feed()          # the wrench's timeout starts with the loop
        self._answer(stamp, msg.header.stamp, resent=True)
        self._hold_if_stale()

    def wrench_callback(self, msg: WrenchStamped) -> None:
        """Keep state k's sensor wrench; answer when its joints are in too."""
        wrench = self._check_frame(msg, 'follower/wrench', (self._sensor_frame,))
        if wrench is None:
            return
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        if not self.health.in_order('follower/wrench', stamp):
            return
        self._wrenches = {stamp: wrench}
        self._wrench_watchdog.feed()
        if self._wrench_watchdog.stale and not self.health.check('follower/wrench'):
            self._hold_q = None                  # readings are back: force control again
            self._controller.reset()
            self._period.reset()
        self._answer(stamp, msg.header.stamp)

    def desired_wrench_callback(self, msg: WrenchStamped) -> None:
        """Take a new desired wrench F_d (kept until the next one)."""
        if self._check_frame(msg, 'follower/desired_wrench',
                             (self._sensor_frame, 'world')) is not None:
            self._desired = msg

    def compensation_wrench_callback(self, msg: WrenchStamped) -> None:
        """Take the supervisor's compensating wrench dF1 (Eq. 28)."""
        if self._check_frame(msg, 'follower/compensation_wrench',
                             (self._sensor_frame, 'world')) is not None:
            self._compensations.add(conversions.stamp_to_nanoseconds(msg.header.stamp), msg,
                                    time.monotonic())
            for stamp, (_, _, header_stamp) in self._states.items():
                self._answer(stamp, header_stamp)

    # --- the step ----------------------------------------------------------------------
    def wait_timer_callback(self) -> None:
        """Answer a deferred state once waiting for its inputs has timed out."""
        for stamp, (_, _, header_stamp) in self._states.items():
            self._answer(stamp, header_stamp)
        self._hold_if_stale()

    def _hold_if_stale(self) -> None:
        """Without wrist readings, answer the newest state by holding position (safe state)."""
        armed = self._state_watchdog.age() <= self._state_watchdog.timeout
        if not self._states or not self.health.check('follower/wrench', armed):
            return
        stamp, (q, qd, header_stamp) = next(iter(self._states.items()))
        if stamp in self._wrenches or (self._answered is not None
                                       and self._answered[0] == stamp):
            return
        if self._hold_q is None:
            self._hold_q = q.copy()
        torque, _ = hold_torque(self._arm, q, qd, self._hold_q)
        command = conversions.make_joint_state(self._names, header_stamp, effort=torque)
        self._command_pub.publish(command)
        self._answered = (stamp, command)

    def _answer(self, stamp: int, header_stamp, resent: bool = False) -> None:
        """Answer state ``stamp`` once its inputs are in; again only if it is resent."""
        if stamp not in self._states or stamp not in self._wrenches:
            return
        if self._answered is not None and self._answered[0] == stamp:
            if resent:
                self._command_pub.publish(self._answered[1])   # the plant sent it again
            return
        compensation, wait = self._compensations.for_state(stamp, time.monotonic())
        if wait:
            return
        q, qd, _ = self._states[stamp]
        worldMsensor = self._arm.placement(q, self._sensor_frame)
        output = self._controller.update(q, qd, self._wrenches[stamp],
                                         conversions.wrench_in_frame(self._desired, worldMsensor),
                                         conversions.wrench_in_frame(compensation, worldMsensor),
                                         self._period.advance(stamp))
        command = conversions.make_joint_state(self._names, header_stamp,
                                               effort=output.torque)
        self._command_pub.publish(command)
        self._answered = (stamp, command)
        if self._error_pub.get_subscription_count():       # nobody in the loop takes it
            self._error_pub.publish(conversions.make_wrench_stamped(
                output.wrench_error, header_stamp, self._sensor_frame))


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(FollowerForceController, 'follower_force_controller', args)


if __name__ == '__main__':
    main()
